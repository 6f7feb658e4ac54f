//! The KHR-2HV's URDF (`docs/khr2hv.urdf`, written from the model) through urdfdom's
//! `check_urdf`, the parser ROS itself uses: it parses, its tree is the model's links under
//! `base_link`, and the tool is seen to refuse a broken copy (a joint to a link not there).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bsproxy_proto::khr2;

/// `check_urdf` and where its libraries are.
struct CheckUrdf {
    program: PathBuf,
    libraries: Option<PathBuf>,
}

impl CheckUrdf {
    /// The one `.ci/run` unpacks into `target/tools/urdf` (with its libraries), else one on
    /// `PATH`; `None` (said, failed under CI) without one.
    fn find() -> Option<CheckUrdf> {
        let unpacked = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/tools/urdf");
        let tool = if unpacked.join("check_urdf").exists() {
            CheckUrdf {
                program: unpacked.join("check_urdf"),
                libraries: Some(unpacked.join("lib")),
            }
        } else {
            CheckUrdf {
                program: "check_urdf".into(),
                libraries: None,
            }
        };
        if tool.run(Path::new("/dev/null")).is_none() {
            bsproxy_e2e::missing(
                "check_urdf is missing (Debian's liburdfdom-tools; `bash .ci/run` unpacks it into target/tools/urdf)",
            );
            return None;
        }
        Some(tool)
    }

    fn run(&self, urdf: &Path) -> Option<Output> {
        let mut command = Command::new(&self.program);
        if let Some(lib) = &self.libraries {
            command.env("LD_LIBRARY_PATH", lib);
        }
        command.arg(urdf).output().ok()
    }
}

#[test]
fn check_urdf_reads_the_models_tree() {
    let Some(check) = CheckUrdf::find() else {
        return;
    };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs/khr2hv.urdf");
    let out = check
        .run(&path)
        .unwrap_or_else(|| panic!("check_urdf did not run"));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "check_urdf refused it: {said}");
    assert!(said.contains("robot name is: khr2hv"), "{said}");
    assert!(
        said.contains(&format!("root Link: {} has", khr2::body::BASE)),
        "{said}"
    );
    for link in khr2::body::links().iter().skip(1) {
        let child = format!(":  {}", link.name);
        assert!(
            said.lines().any(|l| l.trim_end().ends_with(&child)),
            "{} not in the tree: {said}",
            link.name
        );
    }

    // The tool refuses what is broken: a joint whose child is not a link.
    let broken = std::fs::read_to_string(&path).unwrap_or_default().replacen(
        "<child link=\"left_shin_link\"/>",
        "<child link=\"no_such_link\"/>",
        1,
    );
    let copy = std::env::temp_dir().join(format!("khr2hv-broken-{}.urdf", std::process::id()));
    std::fs::write(&copy, broken).unwrap_or_else(|e| panic!("{e}"));
    let out = check.run(&copy);
    let _ = std::fs::remove_file(&copy);
    assert!(
        out.is_some_and(|o| !o.status.success()),
        "check_urdf took a broken URDF"
    );
}
