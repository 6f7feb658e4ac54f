//! The whole simulated robot of protocol.md §9 and its device names: one I2C bus under two names, an
//! RCB-3 on `/dev/ttyUSB0` and a loopback plug on `/dev/ttyS0`, each tty a real pty. A tty can
//! be unplugged and plugged back in (on a new pty, with the board's state kept), as tests of a
//! vanished device need.

use std::collections::BTreeMap;
use std::io;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use bsproxy_proto::device::ids_only;
use bsproxy_proto::DevType;

use crate::i2c::{Eeprom, SimBus, SimDevice, SimFoot, SimIdsOnly, SimImu};
use crate::model::stance::Side;
use crate::replay::Replay;
use crate::serial::{LineFault, LoopbackPlug, PtyDevice, Rcb3Firmware, SerialFirmware};
use crate::timing::SimTiming;

/// The names of the robot's one I2C bus.
pub const I2C_BUS_NAMES: [&str; 2] = ["/dev/i2c/0", "/dev/i2c-0"];
/// The RCB-3's tty.
pub const RCB3_TTY: &str = "/dev/ttyUSB0";
/// The loopback plug's tty.
pub const LOOPBACK_TTY: &str = "/dev/ttyS0";

pub use crate::addr;

/// A device on the robot's bus: where, what a client opens it as, and how it is made.
#[derive(Clone, Copy)]
pub struct OnBus {
    /// Its address.
    pub addr: u8,
    /// The device type a client opens it as (the EEPROM is reached through a generic bus).
    pub dev_type: DevType,
    make: fn(&Power) -> Box<dyn SimDevice>,
}

/// What a device is made with: when the robot powered on, and the recording it follows.
#[derive(Debug, Clone)]
pub struct Power {
    /// Power-on: the models' time zero.
    pub epoch: Instant,
    /// The recording the sensors and servos follow, if any.
    pub replay: Option<Replay>,
}

impl std::fmt::Debug for OnBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at 0x{:02x}", self.dev_type, self.addr)
    }
}

/// The robot's bus, device by device (protocol.md §9): what a scan finds, what each device is, and
/// how the simulator makes it. A device the robot should carry is one line here.
pub const I2C_DEVICES: &[OnBus] = &[
    OnBus {
        addr: addr::LEFT_FOOT,
        dev_type: DevType::Foot,
        make: |p| {
            Box::new(SimFoot::new(Side::Left, p.epoch).replaying(p.replay.clone(), addr::LEFT_FOOT))
        },
    },
    OnBus {
        addr: addr::RIGHT_FOOT,
        dev_type: DevType::Foot,
        make: |p| {
            Box::new(
                SimFoot::new(Side::Right, p.epoch).replaying(p.replay.clone(), addr::RIGHT_FOOT),
            )
        },
    },
    OnBus {
        addr: addr::IMU,
        dev_type: DevType::Imu,
        make: |p| Box::new(SimImu::new(p.epoch).replaying(p.replay.clone(), addr::IMU)),
    },
    OnBus {
        addr: addr::LEFT_HAND,
        dev_type: DevType::Hand,
        make: |_| Box::new(SimIdsOnly::new(ids_only::HAND_ID)),
    },
    OnBus {
        addr: addr::RIGHT_HAND,
        dev_type: DevType::Hand,
        make: |_| Box::new(SimIdsOnly::new(ids_only::HAND_ID)),
    },
    OnBus {
        addr: addr::COMPASS,
        dev_type: DevType::Compass,
        make: |_| Box::new(SimIdsOnly::new(ids_only::COMPASS_ID)),
    },
    OnBus {
        addr: addr::EEPROM,
        dev_type: DevType::GenericI2c,
        make: |_| Box::new(Eeprom::default()),
    },
];

/// The addresses a scan of the robot's bus finds, ascending.
pub fn scan_list() -> Vec<u8> {
    let mut found: Vec<u8> = I2C_DEVICES.iter().map(|d| d.addr).collect();
    found.sort_unstable();
    found
}

/// The addresses where a device of type `dev` sits on the robot's bus, ascending.
pub fn addresses_of(dev: DevType) -> Vec<u8> {
    let mut found: Vec<u8> = I2C_DEVICES
        .iter()
        .filter(|d| d.dev_type == dev)
        .map(|d| d.addr)
        .collect();
    found.sort_unstable();
    found
}

struct Tty {
    firmware: Arc<Mutex<dyn SerialFirmware>>,
    device: Option<PtyDevice>,
}

/// The simulated robot.
pub struct SimRobot {
    bus: SimBus,
    ttys: Mutex<BTreeMap<&'static str, Tty>>,
    trace: bool,
    timing: SimTiming,
}

impl std::fmt::Debug for SimRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimRobot")
            .field("bus", &self.bus)
            .field("ttys", &self.tty_paths())
            .finish()
    }
}

fn lock<T: ?Sized>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The bus with the BrainPack of protocol.md §9 attached, answering at once.
pub fn brainpack_bus(epoch: Instant) -> SimBus {
    brainpack_bus_with(epoch, SimTiming::Instant)
}

/// The bus with the BrainPack of protocol.md §9 attached, with the given timing.
pub fn brainpack_bus_with(epoch: Instant, timing: SimTiming) -> SimBus {
    brainpack_bus_powered(
        &Power {
            epoch,
            replay: None,
        },
        timing,
    )
}

/// The bus with the BrainPack attached, its devices made with `power`.
pub fn brainpack_bus_powered(power: &Power, timing: SimTiming) -> SimBus {
    let bus = SimBus::with_timing(timing);
    for device in I2C_DEVICES {
        bus.attach_boxed(device.addr, (device.make)(power));
    }
    bus
}

impl SimRobot {
    /// Powers the robot on, answering at once: the bus, and both ttys on fresh ptys.
    pub fn start(trace: bool) -> io::Result<SimRobot> {
        SimRobot::start_with(trace, SimTiming::Instant)
    }

    /// Powers the robot on with the given timing (see [`crate::timing`]).
    pub fn start_with(trace: bool, timing: SimTiming) -> io::Result<SimRobot> {
        SimRobot::start_powered(
            trace,
            timing,
            Power {
                epoch: Instant::now(),
                replay: None,
            },
        )
    }

    /// Powers the robot on as `power` says: from its epoch, following its recording if any.
    pub fn start_powered(trace: bool, timing: SimTiming, power: Power) -> io::Result<SimRobot> {
        let now = power.epoch;
        let mut ttys: BTreeMap<&'static str, Tty> = BTreeMap::new();
        let rcb3: Arc<Mutex<dyn SerialFirmware>> = Arc::new(Mutex::new(
            Rcb3Firmware::new(now).replaying(power.replay.clone()),
        ));
        let plug: Arc<Mutex<dyn SerialFirmware>> = Arc::new(Mutex::new(LoopbackPlug));
        for (name, firmware) in [(RCB3_TTY, rcb3), (LOOPBACK_TTY, plug)] {
            let device = Some(PtyDevice::spawn_with(Arc::clone(&firmware), trace, timing)?);
            ttys.insert(name, Tty { firmware, device });
        }
        Ok(SimRobot {
            bus: brainpack_bus_powered(&power, timing),
            ttys: Mutex::new(ttys),
            trace,
            timing,
        })
    }

    /// The I2C bus (clones share it).
    pub fn bus(&self) -> SimBus {
        self.bus.clone()
    }

    /// Whether a name is the robot's I2C bus.
    pub fn is_bus_name(name: &str) -> bool {
        I2C_BUS_NAMES.contains(&name)
    }

    /// The tty names the robot has.
    pub fn tty_names() -> [&'static str; 2] {
        [RCB3_TTY, LOOPBACK_TTY]
    }

    /// The pty slave path behind a tty name, while it is plugged in.
    pub fn tty_path(&self, name: &str) -> Option<PathBuf> {
        lock(&self.ttys)
            .get(name)
            .and_then(|t| t.device.as_ref())
            .map(|d| d.path().to_path_buf())
    }

    /// How many chunks of input the device on a tty has taken, while it is plugged in.
    pub fn tty_handled(&self, name: &str) -> Option<u64> {
        lock(&self.ttys)
            .get(name)
            .and_then(|t| t.device.as_ref())
            .map(PtyDevice::handled)
    }

    /// Every tty name with its current pty path (`None` while unplugged).
    pub fn tty_paths(&self) -> Vec<(&'static str, Option<PathBuf>)> {
        lock(&self.ttys)
            .iter()
            .map(|(name, t)| (*name, t.device.as_ref().map(|d| d.path().to_path_buf())))
            .collect()
    }

    /// Puts `fault` on a tty's line while it is plugged in (a new cable, after a replug, is
    /// clean). Returns whether it was plugged in.
    pub fn set_line_fault(&self, name: &str, fault: LineFault) -> bool {
        lock(&self.ttys)
            .get(name)
            .and_then(|t| t.device.as_ref())
            .map(|d| d.set_line_fault(fault))
            .is_some()
    }

    /// Unplugs a tty: its pty closes and whoever has it open sees a hangup. Returns whether it
    /// was plugged in.
    pub fn unplug(&self, name: &str) -> bool {
        let device = lock(&self.ttys).get_mut(name).and_then(|t| t.device.take());
        device.map(PtyDevice::unplug).is_some()
    }

    /// Plugs a tty back in, on a new pty, with its firmware's state kept. Returns the new path.
    pub fn replug(&self, name: &str) -> io::Result<Option<PathBuf>> {
        let mut ttys = lock(&self.ttys);
        let Some(tty) = ttys.get_mut(name) else {
            return Ok(None);
        };
        if tty.device.is_none() {
            tty.device = Some(PtyDevice::spawn_with(
                Arc::clone(&tty.firmware),
                self.trace,
                self.timing,
            )?);
        }
        Ok(tty.device.as_ref().map(|d| d.path().to_path_buf()))
    }
}
