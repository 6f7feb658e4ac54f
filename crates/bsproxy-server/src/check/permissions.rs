//! Whether the service could open a device: the unit runs the daemon as user `bsproxy` with
//! the supplementary groups `dialout` and `i2c`, and the device's owner, group and mode decide.
//! Read from `/etc/passwd` and `/etc/group`, as the service would be at its start.

use std::collections::BTreeSet;
use std::os::unix::fs::MetadataExt;
use std::path::Path;

/// The service's user, as `dist/bsproxy.service` runs it.
const SERVICE_USER: &str = "bsproxy";
/// The unit's `SupplementaryGroups=`.
const UNIT_GROUPS: [&str; 2] = ["dialout", "i2c"];

/// One line of `/etc/group`: its name, gid and members.
struct Group {
    name: String,
    gid: u32,
    members: Vec<String>,
}

fn groups() -> Vec<Group> {
    std::fs::read_to_string("/etc/group")
        .unwrap_or_default()
        .lines()
        .filter_map(|line| {
            let mut fields = line.split(':');
            let name = fields.next()?.to_string();
            let gid = fields.nth(1)?.parse().ok()?;
            let members = fields
                .next()
                .unwrap_or_default()
                .split(',')
                .filter(|m| !m.is_empty())
                .map(str::to_string)
                .collect();
            Some(Group { name, gid, members })
        })
        .collect()
}

/// The service user's uid and primary gid, if the user exists.
fn service_user() -> Option<(u32, u32)> {
    std::fs::read_to_string("/etc/passwd")
        .ok()?
        .lines()
        .find_map(|line| {
            let fields: Vec<&str> = line.split(':').collect();
            match fields.as_slice() {
                [name, _, uid, gid, ..] if *name == SERVICE_USER => {
                    Some((uid.parse().ok()?, gid.parse().ok()?))
                }
                _ => None,
            }
        })
}

/// A user's name by uid, from `/etc/passwd`.
fn user_name(uid: u32) -> String {
    std::fs::read_to_string("/etc/passwd")
        .unwrap_or_default()
        .lines()
        .find_map(|line| {
            let fields: Vec<&str> = line.split(':').collect();
            match fields.as_slice() {
                [name, _, id, ..] if id.parse() == Ok(uid) => Some(name.to_string()),
                _ => None,
            }
        })
        .unwrap_or_else(|| uid.to_string())
}

/// A sentence on whether the service can read and write `path`.
pub fn of(path: &Path) -> String {
    let meta = match std::fs::metadata(path) {
        Ok(meta) => meta,
        Err(e) => return format!("cannot stat {}: {e}", path.display()),
    };
    let all = groups();
    let group_name = |gid: u32| {
        all.iter()
            .find(|g| g.gid == gid)
            .map_or_else(|| gid.to_string(), |g| g.name.clone())
    };
    let mode = meta.mode() & 0o777;
    let owner = format!(
        "{}:{} {:04o}",
        user_name(meta.uid()),
        group_name(meta.gid()),
        mode
    );
    let user = service_user();
    let mut service_gids: BTreeSet<u32> = all
        .iter()
        .filter(|g| {
            UNIT_GROUPS.contains(&g.name.as_str()) || g.members.iter().any(|m| m == SERVICE_USER)
        })
        .map(|g| g.gid)
        .collect();
    if let Some((_, gid)) = user {
        service_gids.insert(gid);
    }
    let can = mode & 0o006 == 0o006
        || (service_gids.contains(&meta.gid()) && mode & 0o060 == 0o060)
        || user.is_some_and(|(uid, _)| uid == meta.uid() && mode & 0o600 == 0o600);
    let who = match user {
        Some(_) => format!("user {SERVICE_USER} with groups {}", UNIT_GROUPS.join(", ")),
        None => format!(
            "no user {SERVICE_USER} on this machine yet; with groups {}",
            UNIT_GROUPS.join(", ")
        ),
    };
    if can {
        format!("the service ({who}) can open it ({owner})")
    } else {
        format!(
            "the service ({who}) cannot open it ({owner}): give it to group i2c (I2C) or \
             dialout (ttys), mode 0660, with a udev rule"
        )
    }
}
