//! Where a device name leads: on real hardware a canonical path the device policy allows (the
//! key under which clients share it, whatever name each opened it by), on the simulated
//! robot one of its buses or ttys. The opener that goes with it is how its actor opens it.

use std::path::Path;
use std::sync::Arc;

use bsproxy_proto::{DevClass, DevType};
use bsproxy_sim::SimRobot;

use crate::devices::i2c::I2cOpener;
use crate::devices::policy::{DevicePolicy, PolicyError};
use crate::devices::registry::ResourceKey;
use crate::devices::serial::TtyOpener;

/// Where devices come from.
#[derive(Clone)]
pub enum DeviceSource {
    /// Real Linux devices: `/dev/i2c-N` and ttys.
    Linux,
    /// The simulated robot.
    Sim(Arc<SimRobot>),
}

impl std::fmt::Debug for DeviceSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSource::Linux => f.write_str("Linux"),
            DeviceSource::Sim(_) => f.write_str("Sim"),
        }
    }
}

/// A name that leads nowhere a handle of its type can go.
#[derive(Debug, thiserror::Error)]
pub enum NameError {
    /// The device policy refused the name.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// An I2C bus asked for as a serial port.
    #[error("device '{name}' is an I2C bus; a {dev} needs a serial port")]
    IsBus {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// A serial port asked for as an I2C bus.
    #[error("device '{name}' is a serial port; a {dev} needs an I2C bus")]
    IsTty {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// The simulated robot has no such device.
    #[error(
        "device '{name}' does not exist on the simulated robot (I2C: {buses}; serial: {ttys})"
    )]
    Missing {
        /// The name.
        name: String,
        /// The robot's buses.
        buses: String,
        /// The robot's ttys.
        ttys: String,
    },
}

impl DeviceSource {
    /// The bus `name` leads to for a handle of type `dev`, under `policy`.
    pub fn bus(
        &self,
        policy: &DevicePolicy,
        dev: DevType,
        name: &str,
    ) -> Result<(ResourceKey, I2cOpener), NameError> {
        policy.check_name(name)?;
        match self {
            DeviceSource::Sim(robot) if SimRobot::is_bus_name(name) => {
                Ok((ResourceKey::SimBus, I2cOpener::Sim(robot.bus())))
            }
            DeviceSource::Sim(_) => Err(sim_miss(name, dev, DevClass::I2c)),
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok((
                    ResourceKey::I2cPath(path.clone()),
                    I2cOpener::Linux {
                        name: name.to_string(),
                        path,
                    },
                ))
            }
        }
    }

    /// The tty `name` leads to for a handle of type `dev`, under `policy`.
    pub fn tty(
        &self,
        policy: &DevicePolicy,
        dev: DevType,
        name: &str,
    ) -> Result<(ResourceKey, TtyOpener), NameError> {
        policy.check_name(name)?;
        match self {
            DeviceSource::Sim(robot) => {
                match SimRobot::tty_names().into_iter().find(|t| *t == name) {
                    Some(tty) => Ok((
                        ResourceKey::SimTty(tty),
                        TtyOpener::Sim(Arc::clone(robot), tty),
                    )),
                    None => Err(sim_miss(name, dev, DevClass::Serial)),
                }
            }
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok((
                    ResourceKey::TtyPath(path.clone()),
                    TtyOpener::Path {
                        name: name.to_string(),
                        path,
                        policy: policy.clone(),
                    },
                ))
            }
        }
    }

    /// The key of the tty a configured name (an `rcb3` entry, a failsafe's) names, if it is
    /// one there is now: the operator's names are taken as written, symlinks followed.
    pub fn tty_key(&self, name: &str) -> Option<ResourceKey> {
        match self {
            DeviceSource::Sim(_) => SimRobot::tty_names()
                .into_iter()
                .find(|t| *t == name)
                .map(ResourceKey::SimTty),
            DeviceSource::Linux => std::fs::canonicalize(Path::new(name))
                .ok()
                .map(ResourceKey::TtyPath),
        }
    }

    /// The ttys the device source itself knows as RCB-3s': the simulated robot's.
    pub fn known_rcb3(&self) -> Vec<ResourceKey> {
        match self {
            DeviceSource::Sim(_) => vec![ResourceKey::SimTty(bsproxy_sim::robot::RCB3_TTY)],
            DeviceSource::Linux => Vec::new(),
        }
    }
}

/// The canonical path of a real tty's key (for texts), or the simulated tty's name.
pub fn key_text(key: &ResourceKey) -> String {
    match key {
        ResourceKey::I2cPath(p) | ResourceKey::TtyPath(p) => p.display().to_string(),
        ResourceKey::SimBus => bsproxy_sim::robot::I2C_BUS_NAMES.join(" and "),
        ResourceKey::SimTty(name) => (*name).to_string(),
    }
}

/// Why the simulated robot has no `name` for a handle of `class`.
fn sim_miss(name: &str, dev: DevType, class: DevClass) -> NameError {
    let name = name.to_string();
    let is_tty = SimRobot::tty_names().contains(&name.as_str());
    match class {
        DevClass::Serial if SimRobot::is_bus_name(&name) => NameError::IsBus { name, dev },
        DevClass::I2c if is_tty => NameError::IsTty { name, dev },
        DevClass::I2c | DevClass::Serial => NameError::Missing {
            name,
            buses: bsproxy_sim::robot::I2C_BUS_NAMES.join(", "),
            ttys: SimRobot::tty_names().join(", "),
        },
    }
}
