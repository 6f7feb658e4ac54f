//! The BotSense IP Proxy protocol, as bytes in and values out: this crate does no I/O, keeps no
//! clock and spawns nothing.
//!
//! It holds the TCP wire protocol (framing, requests, responses; SPEC §2–§7) and the two device
//! protocols below it, the BrainPack I2C firmware interface ([`brainpack`], SPEC §7.4) and the
//! RCB-3 serial frames ([`rcb3`], SPEC §7.5), so that the server, the client and the simulator
//! share one implementation of every rule.
//!
//! Layout:
//! - [`limits`]: the size limits of SPEC §2.
//! - [`ids`]: message ids, pass/fail, device types and classes.
//! - [`values`]: newtypes for the numbers a message carries (tid, handle, address, …).
//! - [`text`]: the ASCII zero-terminated strings of the wire.
//! - [`line`](mod@line): RS-232 line settings (the ioctl body).
//! - [`command`]: device commands (DevCmd) and their replies.
//! - [`frame`]: the incremental frame decoders for both directions.
//! - [`request`], [`response`]: typed messages with their encoders and decoders.
//! - [`error`]: the typed decode and encode errors, whose `Display` is a fail response's text.

pub mod brainpack;
pub mod command;
mod cursor;
pub mod error;
pub mod frame;
pub mod ids;
pub mod limits;
pub mod line;
pub mod rcb3;
pub mod request;
pub mod response;
pub mod text;
pub mod values;

pub use command::{BrainpackCommand, CommandReply, DeviceCommand, DeviceIds, Rcb3Command};
pub use error::{DecodeError, EncodeError, FrameError};
pub use frame::{decode_request_frame, decode_response_frame, RequestFrame, ResponseFrame};
pub use ids::{DevClass, DevType, MsgId, PassFail};
pub use line::{DataBits, LineSettings, Parity, StopBits};
pub use request::Request;
pub use response::{Outcome, Reply, ReplyKind, Response};
pub use text::AsciiZ;
pub use values::{
    Handle, I2cAddr, LogLevel, Orientation, PlayIndex, ReadLen, ServoId, ServoPos, ServoSpeed, Tid,
};
