//! The client's typed errors as the Python exceptions of `bsproxy._errors`, chosen by the
//! error's kind (never by its text) and keeping the server's words and the details (why a
//! connection was refused, how a bus failed, which servo limit).

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::proto::device::i2c::BusFault;
use bsproxy_client::proto::fail::Rejection;
use bsproxy_client::{DeviceFault, Error, RefusalKind};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Why a call failed: the client's error, or a Python error raised on the way.
#[derive(Debug)]
pub enum Failure {
    /// The client library's error.
    Client(Error),
    /// A Python exception (a bad argument, an interrupt).
    Python(PyErr),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Failure {
        Failure::Client(e)
    }
}

impl From<PyErr> for Failure {
    fn from(e: PyErr) -> Failure {
        Failure::Python(e)
    }
}

/// What a call's future yields.
pub type Outcome<T> = Result<T, Failure>;

impl Failure {
    /// The exception to raise.
    pub fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Python(e) => e,
            Failure::Client(e) => exception(py, &e).unwrap_or_else(|lookup| {
                // The package's own module is missing: still an error, never a panic.
                PyRuntimeError::new_err(format!("{e} (and bsproxy._errors failed: {lookup})"))
            }),
        }
    }
}

/// The name of the exception class of `e`, and its details.
fn class_of(e: &Error) -> (&'static str, Vec<(&'static str, Detail)>) {
    match e {
        Error::Connect { .. } => ("ConnectError", vec![]),
        Error::Rejected { reason, .. } => (
            "RefusedError",
            vec![("reason", Detail::Text(rejection(*reason)))],
        ),
        Error::Refused(refusal) => refused(&refusal.kind),
        Error::Link { .. } => ("LinkLostError", vec![]),
        Error::Protocol(_) => ("ProtocolError", vec![]),
        Error::Timeout { .. } => ("RequestTimeoutError", vec![]),
        Error::Invalid(_) => ("InvalidRequestError", vec![]),
        Error::Setup(_) => ("ConnectError", vec![]),
    }
}

/// The class of what the server (or this library's limit check) refused, and its details.
fn refused(kind: &RefusalKind) -> (&'static str, Vec<(&'static str, Detail)>) {
    match kind {
        RefusalKind::Forbidden => ("ForbiddenError", vec![]),
        RefusalKind::OutsideLimits(limits) => {
            let details = limits.as_ref().map_or_else(Vec::new, |l| {
                vec![
                    ("servo", Detail::Int(i64::from(l.servo.get()))),
                    ("degrees", Detail::Float(raw_to_degrees(l.pos.get()))),
                    ("minimum", Detail::Float(l.range.min_degrees())),
                    ("maximum", Detail::Float(l.range.max_degrees())),
                ]
            });
            ("OutsideLimitsError", details)
        }
        RefusalKind::Device(DeviceFault::Bus(BusFault::NoAcknowledge)) => {
            ("NoAcknowledgeError", vec![])
        }
        RefusalKind::Device(DeviceFault::Bus(other)) => (
            "BusFaultError",
            vec![("fault", Detail::Text(bus_fault(*other)))],
        ),
        RefusalKind::Device(DeviceFault::Timeout) => ("DeviceTimeoutError", vec![]),
        RefusalKind::Other => ("RequestRefusedError", vec![]),
    }
}

/// A detail an exception carries as an attribute.
enum Detail {
    Text(&'static str),
    Int(i64),
    Float(f64),
}

fn rejection(r: Rejection) -> &'static str {
    match r {
        Rejection::Full => "full",
        Rejection::NotAllowed => "not_allowed",
        Rejection::Evicted => "evicted",
        Rejection::CutOff => "cut_off",
        Rejection::Other => "other",
    }
}

fn bus_fault(f: BusFault) -> &'static str {
    match f {
        BusFault::NoAcknowledge => "no_acknowledge",
        BusFault::ArbitrationLoss => "arbitration_lost",
        BusFault::Bus => "bus_error",
        BusFault::Overrun => "overrun",
        BusFault::Timeout => "bus_timeout",
    }
}

fn exception(py: Python<'_>, e: &Error) -> PyResult<PyErr> {
    let (name, details) = class_of(e);
    let class = py.import("bsproxy._errors")?.getattr(name)?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("server_text", e.server_text())?;
    for (key, detail) in details {
        match detail {
            Detail::Text(t) => kwargs.set_item(key, t)?,
            Detail::Int(n) => kwargs.set_item(key, n)?,
            Detail::Float(x) => kwargs.set_item(key, x)?,
        }
    }
    Ok(PyErr::from_value(
        class.call((e.to_string(),), Some(&kwargs))?,
    ))
}
