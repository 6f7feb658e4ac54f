//! What calls return: small frozen classes with named fields in the robot's units (pressure
//! counts, g, degrees), and tuples; never bytes a user must decode, except from raw I/O,
//! whose answer is bytes.

use bsproxy_client::device::Imu;
use bsproxy_client::proto::device::foot::{FootReadings, SENSORS};
use bsproxy_client::proto::device::imu::ImuReadings;
use bsproxy_client::proto::device::servo_limits::ServoLimits;
use bsproxy_client::proto::khr2;
use bsproxy_client::proto::DevType;
use bsproxy_client::ServerVersion;
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use pyo3::types::{PyIterator, PyTuple};

/// A sequence that becomes a Python tuple.
#[derive(Debug, Clone)]
pub struct Tuple<T>(pub Vec<T>);

impl<'py, T: IntoPyObject<'py>> IntoPyObject<'py> for Tuple<T> {
    type Target = PyTuple;
    type Output = Bound<'py, PyTuple>;
    type Error = PyErr;

    fn into_pyobject(self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.0)
    }
}

/// The sole's sensors come first, then the toes' (protocol.md §7.1).
const SOLE: usize = 6;

/// One reading of a BrainPack foot: eight pressures, 0..255 each, six on the sole (left to
/// right, front to heel) then the left and the right toe. Indexable and iterable like a tuple.
#[pyclass(module = "bsproxy", frozen, eq, hash, sequence)]
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Pressures {
    values: FootReadings,
    calibrated: bool,
}

impl Pressures {
    /// A reading, raw or calibrated.
    pub fn new(values: FootReadings, calibrated: bool) -> Pressures {
        Pressures { values, calibrated }
    }
}

#[pymethods]
impl Pressures {
    /// The eight pressures, in sensor order.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.values)
    }

    /// The six sole pressures.
    #[getter]
    fn sole<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.values.iter().take(SOLE))
    }

    /// The two toe pressures, left then right.
    #[getter]
    fn toes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.values.iter().skip(SOLE))
    }

    /// The sum of the eight.
    #[getter]
    fn total(&self) -> u32 {
        self.values.iter().map(|&v| u32::from(v)).sum()
    }

    /// Whether the reading is calibrated (relative to the zero mark) rather than raw.
    #[getter]
    fn calibrated(&self) -> bool {
        self.calibrated
    }

    fn __len__(&self) -> usize {
        SENSORS
    }

    fn __getitem__(&self, index: isize) -> PyResult<u16> {
        let at = if index < 0 {
            SENSORS.checked_sub(index.unsigned_abs())
        } else {
            usize::try_from(index).ok()
        };
        at.and_then(|i| self.values.get(i).copied())
            .ok_or_else(|| PyIndexError::new_err("a foot has 8 sensors"))
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyIterator>> {
        PyTuple::new(py, self.values)?.try_iter()
    }

    fn __repr__(&self) -> String {
        let kind = if self.calibrated { "calibrated" } else { "raw" };
        format!("Pressures({kind}, values={:?})", self.values)
    }
}

/// One reading of the BrainPack accelerometer: x, y, z in g (1 g at rest on the axis pointing
/// down), and the three raw bytes they come from.
#[pyclass(module = "bsproxy", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct Acceleration {
    raw: ImuReadings,
    calibrated: bool,
}

impl Acceleration {
    /// A reading, raw or calibrated.
    pub fn new(raw: ImuReadings, calibrated: bool) -> Acceleration {
        Acceleration { raw, calibrated }
    }

    fn axis(&self, i: usize) -> f64 {
        self.raw.get(i).map_or(f64::NAN, |&v| Imu::to_g(v))
    }
}

#[pymethods]
impl Acceleration {
    /// Along x, in g.
    #[getter]
    fn x(&self) -> f64 {
        self.axis(0)
    }

    /// Along y, in g.
    #[getter]
    fn y(&self) -> f64 {
        self.axis(1)
    }

    /// Along z, in g.
    #[getter]
    fn z(&self) -> f64 {
        self.axis(2)
    }

    /// The three raw bytes, 128 being 0 g and 64 counts a g.
    #[getter]
    fn raw<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.raw)
    }

    /// Whether the reading is calibrated rather than raw.
    #[getter]
    fn calibrated(&self) -> bool {
        self.calibrated
    }

    fn __repr__(&self) -> String {
        format!(
            "Acceleration(x={:+.3}, y={:+.3}, z={:+.3} g)",
            self.x(),
            self.y(),
            self.z()
        )
    }
}

/// A BrainPack device's identity: its id, what type that id names, its firmware version.
#[pyclass(module = "bsproxy", frozen, eq, hash, get_all)]
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct DeviceIds {
    /// The device id (0x4246 for a foot).
    device_id: u16,
    /// The type the id names ("BrainPack foot"), or None for an id no type has.
    kind: Option<String>,
    /// The firmware version.
    version: u8,
}

impl From<bsproxy_client::proto::DeviceIds> for DeviceIds {
    fn from(ids: bsproxy_client::proto::DeviceIds) -> DeviceIds {
        DeviceIds {
            device_id: ids.dev_id,
            kind: DevType::from_brainpack_id(ids.dev_id).map(|t| t.to_string()),
            version: ids.version,
        }
    }
}

#[pymethods]
impl DeviceIds {
    fn __repr__(&self) -> String {
        format!(
            "DeviceIds(device_id={:#06x}, kind={:?}, version={})",
            self.device_id,
            self.kind.as_deref().unwrap_or("unknown"),
            self.version
        )
    }
}

/// The server's version reply, split into its fields.
#[pyclass(module = "bsproxy", frozen, eq, hash, get_all)]
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Version {
    /// The whole text.
    text: String,
    /// The server's name.
    name: String,
    /// `x.y.z`.
    version: String,
    /// `yyyy.mm.dd`.
    build_date: String,
    /// `hh.mm.ss`.
    build_time: String,
}

impl From<ServerVersion> for Version {
    fn from(v: ServerVersion) -> Version {
        Version {
            text: v.text,
            name: v.name,
            version: v.version,
            build_date: v.build_date,
            build_time: v.build_time,
        }
    }
}

#[pymethods]
impl Version {
    fn __repr__(&self) -> String {
        format!("Version({:?})", self.text)
    }

    fn __str__(&self) -> String {
        self.text.clone()
    }
}

/// One servo's limits: its channel, the KHR-2 joint on it, and the angles it may take, in the
/// servo's degrees.
#[pyclass(module = "bsproxy", frozen, get_all)]
#[derive(Debug, Clone)]
pub struct ServoLimit {
    /// The RCB-3 channel, 0..23.
    servo: u8,
    /// The KHR-2 joint on it (`left knee`), or `None` where a KHR-2 has no servo.
    joint: Option<&'static str>,
    /// The joint's URDF and ROS 2 name (`left_knee`), or `None`.
    ros_name: Option<&'static str>,
    /// The lowest angle.
    minimum: f64,
    /// The highest angle.
    maximum: f64,
}

#[pymethods]
impl ServoLimit {
    fn __repr__(&self) -> String {
        format!(
            "ServoLimit(servo={}, joint={}, minimum={:+.1}, maximum={:+.1})",
            self.servo,
            self.ros_name
                .map_or("None".to_owned(), |n| format!("{n:?}")),
            self.minimum,
            self.maximum
        )
    }
}

/// Every servo's limits, in channel order.
pub fn limits_table(limits: &ServoLimits) -> Tuple<ServoLimit> {
    Tuple(
        limits
            .iter()
            .map(|(servo, range)| {
                let joint = khr2::joint_on(servo);
                ServoLimit {
                    servo: servo.get(),
                    joint: joint.map(|j| j.name),
                    ros_name: joint.map(|j| j.ros_name),
                    minimum: range.min_degrees(),
                    maximum: range.max_degrees(),
                }
            })
            .collect(),
    )
}
