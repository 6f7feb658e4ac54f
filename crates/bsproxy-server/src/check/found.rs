//! Which devices the check looks at: on Linux, every `/dev` name the policy allows that leads
//! to an I2C adapter or a tty (each device once, by the first name found); on the simulated
//! robot, its bus and its ttys.

use std::collections::BTreeSet;
use std::os::unix::fs::{FileTypeExt, MetadataExt};

use bsproxy_sim::SimRobot;

use crate::devices::i2c::I2cOpener;
use crate::devices::policy::{DeviceKind, DevicePolicy};
use crate::devices::serial::TtyOpener;
use crate::devices::{DeviceSource, ResourceKey};

/// One device to check.
pub enum Candidate {
    /// An I2C bus.
    Bus {
        name: String,
        key: ResourceKey,
        opener: I2cOpener,
    },
    /// A tty.
    Tty {
        name: String,
        key: ResourceKey,
        opener: TtyOpener,
    },
}

/// Where device names live.
const DIRS: [&str; 4] = [
    "/dev",
    "/dev/i2c",
    "/dev/serial/by-id",
    "/dev/serial/by-path",
];

/// The devices of `devices` that `policy` allows, buses first.
pub fn candidates(policy: &DevicePolicy, devices: &DeviceSource) -> Vec<Candidate> {
    match devices {
        DeviceSource::Sim(robot) => sim(robot),
        DeviceSource::Linux => linux(policy),
    }
}

fn sim(robot: &std::sync::Arc<SimRobot>) -> Vec<Candidate> {
    let mut all = vec![Candidate::Bus {
        name: bsproxy_sim::robot::I2C_BUS_NAMES[1].to_string(),
        key: ResourceKey::SimBus,
        opener: I2cOpener::Sim(robot.bus()),
    }];
    for tty in SimRobot::tty_names() {
        all.push(Candidate::Tty {
            name: tty.to_string(),
            key: ResourceKey::SimTty(tty),
            opener: TtyOpener::Sim(std::sync::Arc::clone(robot), tty),
        });
    }
    all
}

fn linux(policy: &DevicePolicy) -> Vec<Candidate> {
    let mut names: Vec<String> = DIRS
        .iter()
        .filter_map(|dir| std::fs::read_dir(dir).ok())
        .flat_map(|entries| entries.flatten())
        .filter_map(|entry| entry.path().to_str().map(str::to_string))
        .collect();
    names.sort();
    let mut seen = BTreeSet::new();
    let (mut buses, mut ttys) = (Vec::new(), Vec::new());
    for name in names {
        let Ok(path) = policy.resolve(&name) else {
            continue;
        };
        let Ok(meta) = std::fs::metadata(&path) else {
            continue;
        };
        if !meta.file_type().is_char_device() || !seen.insert(path.clone()) {
            continue;
        }
        let major = libc::major(meta.rdev());
        if DeviceKind::I2cAdapter.accepts(major) {
            buses.push(Candidate::Bus {
                key: ResourceKey::I2cPath(path.clone()),
                opener: I2cOpener::Linux {
                    name: name.clone(),
                    path,
                },
                name,
            });
        } else if DeviceKind::Tty.accepts(major) {
            ttys.push(Candidate::Tty {
                key: ResourceKey::TtyPath(path.clone()),
                opener: TtyOpener::Path {
                    name: name.clone(),
                    path,
                    policy: policy.clone(),
                },
                name,
            });
        }
    }
    buses.extend(ttys);
    buses
}
