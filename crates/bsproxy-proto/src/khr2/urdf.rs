//! The KHR-2HV's URDF, written from the model (the joints' names, axes and limits, the body's
//! links and origins): what `docs/khr2hv.urdf` holds, what the Foxglove bridge serves to the 3D
//! panel and the Zenoh bridge publishes as `/robot_description`. Boxes and cylinders, no
//! meshes; the geometry is approximate (the file says so).

use std::fmt::Write;

use super::body::{links, Shape};

/// The servos' speed at their fastest, rad/s: 90° in 0.15 s (protocol.md §7.5).
const VELOCITY: f64 = std::f64::consts::FRAC_PI_2 / 0.15;
/// The servos' torque, N·m (about 10 kg·cm, a KRS-788HV's; only for the URDF's limit tag).
const EFFORT: f64 = 1.0;

/// Three numbers to a tenth of a millimetre (lengths).
fn xyz(v: [f64; 3]) -> String {
    triple(v, 4)
}

/// Three angles to a microradian.
fn angles(v: [f64; 3]) -> String {
    triple(v, 6)
}

fn triple(v: [f64; 3], digits: usize) -> String {
    let n = |x: f64| {
        let s = format!("{x:.digits$}");
        // Zero as 0, never -0.0000: a sign a reader would look for a reason for.
        if s.trim_start_matches(['-', '0', '.']).is_empty() {
            "0".to_string()
        } else {
            s
        }
    };
    format!("{} {} {}", n(v[0]), n(v[1]), n(v[2]))
}

/// A shape's geometry tag and its origin's `xyz` and `rpy`.
fn geometry(shape: &Shape) -> (String, String, String) {
    match *shape {
        Shape::Box { size, center } => (
            format!("<box size=\"{}\"/>", xyz(size)),
            xyz(center),
            angles([0.0; 3]),
        ),
        Shape::Cylinder {
            radius,
            length,
            center,
            rpy,
        } => (
            format!("<cylinder radius=\"{radius:.4}\" length=\"{length:.4}\"/>"),
            xyz(center),
            angles(rpy),
        ),
    }
}

/// The URDF.
pub fn urdf() -> String {
    let mut out = String::new();
    out += "<?xml version=\"1.0\"?>\n";
    out += "<!-- The Kondo KHR-2HV, written by bsproxy from its model (crates/bsproxy-proto/src/khr2/).\n";
    out +=
        "     APPROXIMATE geometry: boxes and cylinders, no meshes. Kondo publishes no segment\n";
    out +=
        "     lengths; the joints' positions are the public Webots model's joint anchors taken\n";
    out += "     as facts, the shapes about the robot's size (35 cm, 1.2 kg). Not manufacturer\n";
    out +=
        "     data: +-5 mm. Joint names are the JointState names bsproxy publishes; limits are\n";
    out += "     the daemon's default servo limits about each joint's axis. -->\n";
    out += "<robot name=\"khr2hv\">\n";
    out += "  <material name=\"body\"><color rgba=\"0.75 0.75 0.78 1\"/></material>\n";
    for link in links() {
        let _ = writeln!(out, "  <link name=\"{}\">", link.name);
        if let Some(shape) = &link.shape {
            let (geometry, at, rpy) = geometry(shape);
            let _ = writeln!(
                out,
                "    <visual><origin xyz=\"{at}\" rpy=\"{rpy}\"/><geometry>{geometry}</geometry><material name=\"body\"/></visual>",
            );
            let _ = writeln!(
                out,
                "    <collision><origin xyz=\"{at}\" rpy=\"{rpy}\"/><geometry>{geometry}</geometry></collision>",
            );
        }
        out += "  </link>\n";
    }
    for link in links() {
        let Some(parent) = link.parent else { continue };
        let origin = xyz(link.origin);
        let rpy = angles(link.rpy);
        match &link.joint {
            Some(joint) => {
                let (lo, hi) = joint.limits;
                let _ = writeln!(
                    out,
                    "  <joint name=\"{}\" type=\"revolute\">\n    <parent link=\"{parent}\"/><child link=\"{}\"/>\n    <origin xyz=\"{origin}\" rpy=\"{rpy}\"/><axis xyz=\"{}\"/>\n    <limit lower=\"{:.6}\" upper=\"{:.6}\" effort=\"{EFFORT}\" velocity=\"{VELOCITY:.4}\"/>\n  </joint>",
                    joint.ros_name,
                    link.name,
                    xyz(joint.axis.unit()),
                    lo.to_radians(),
                    hi.to_radians(),
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "  <joint name=\"{}_joint\" type=\"fixed\">\n    <parent link=\"{parent}\"/><child link=\"{}\"/>\n    <origin xyz=\"{origin}\" rpy=\"{rpy}\"/>\n  </joint>",
                    link.name, link.name
                );
            }
        }
    }
    out += "</robot>\n";
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    /// The repository's copy is this model's URDF: after changing the model,
    /// `BSPROXY_WRITE_URDF=1 cargo test -p bsproxy-proto urdf` rewrites it.
    #[test]
    fn the_repositorys_urdf_is_the_models() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/khr2hv.urdf");
        let urdf = super::urdf();
        if std::env::var_os("BSPROXY_WRITE_URDF").is_some() {
            std::fs::write(&path, &urdf).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == urdf,
            "docs/khr2hv.urdf is not the model's: BSPROXY_WRITE_URDF=1 cargo test -p bsproxy-proto urdf"
        );
        for joint in crate::khr2::JOINTS {
            assert!(urdf.contains(&format!(
                "<joint name=\"{}\" type=\"revolute\">",
                joint.ros_name
            )));
        }
    }
}
