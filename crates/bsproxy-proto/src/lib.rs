//! The BotSense IP Proxy protocol, as bytes in and values out: this crate does no I/O, keeps no
//! clock and spawns nothing.
//!
//! It holds the TCP wire protocol (framing, requests, responses; protocol.md §2–§7) and, per device
//! type, its commands and both sides of its firmware exchange ([`device`]), so that the server,
//! the client and the simulator share one implementation of every rule.
//!
//! Layout:
//! - [`limits`]: the size limits of protocol.md §2.
//! - [`ids`]: message ids, pass/fail and the device classes (written by one macro).
//! - [`values`]: newtypes for the numbers a message carries (tid, handle, address, …) and
//!   their range error.
//! - [`text`]: the ASCII zero-terminated strings of the wire.
//! - [`line`](mod@line): RS-232 line settings (the ioctl body).
//! - [`device`]: one module per device type (commands, replies, codecs, firmware exchanges)
//!   and the `devices!` list that registers each type with one line.
//! - [`frame`]: the incremental frame decoders for both directions.
//! - [`request`], [`response`]: typed messages with their encoders and decoders;
//!   [`on_handle`]: the requests of an open handle by its class, as the server acts on them.
//! - [`buf`]: where encoders write, and the one place a frame's length is patched in.
//! - [`error`]: the typed decode and encode errors, whose `Display` is a fail response's text.
//! - [`fail`]: what a fail text says went wrong, by the way it begins: one mapping for both ends.
//! - [`khr2`]: the KHR-2HV as its RCB-3 is wired: the joint on each channel, its axis, its
//!   sense and its limits.

pub mod buf;
mod cursor;
pub mod device;
pub mod error;
pub mod fail;
pub mod frame;
pub mod ids;
pub mod khr2;
pub mod limits;
pub mod line;
pub mod on_handle;
pub mod request;
pub mod response;
pub mod text;
pub mod values;
mod wire;

pub use buf::FrameBuf;
pub use device::brainpack::DeviceIds;
pub use device::foot::FootCmd;
pub use device::ids_only::IdsOnlyCmd;
pub use device::imu::ImuCmd;
pub use device::rcb3::Rcb3Cmd;
pub use device::DevType;
pub use device::{CommandReply, DeviceCommand, FirmwareError};
pub use error::{DecodeError, EncodeError, FrameError};
pub use frame::{decode_request_frame, decode_response_frame, RequestFrame, ResponseFrame};
pub use ids::{DevClass, MsgId, PassFail};
pub use line::{DataBits, LineSettings, Parity, StopBits};
pub use on_handle::{I2cRequest, SerialRequest};
pub use request::Request;
pub use response::{Outcome, Reply, ReplyKind, Response};
pub use text::AsciiZ;
pub use values::{
    Handle, I2cAddr, LogLevel, Orientation, PlayIndex, RangeError, ReadLen, ServoId, ServoPos,
    ServoSpeed, Tid,
};
