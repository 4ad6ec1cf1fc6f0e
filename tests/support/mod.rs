//! What every integration test shares, one copy each: the repository root, scratch folders
//! that clean up after themselves, the Python with `rosbags`, and private ROS domains
//! ([`domain`]). Each test binary uses a different part of it.
#![allow(dead_code)]

pub mod domain;

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

#[allow(unused_imports)]
pub use domain::{domain, Domain};

/// The opt-out: with `CLOTH_SIM_ALLOW_NO_PYTHON=1` a test that finds no usable Python is
/// skipped (and says so); without it, it fails.
pub const ALLOW_NO_PYTHON: &str = "CLOTH_SIM_ALLOW_NO_PYTHON";

/// The repository root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty folder under `target/tmp`, unique per call, removed when dropped (kept,
/// and named on stderr, when the test is failing, to look at).
pub struct Scratch(PathBuf);

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("scratch kept for the failing test: {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A [`Scratch`] folder named after `tag`.
pub fn scratch(tag: &str) -> Scratch {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = root().join("target/tmp").join(format!(
        "{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// The Python that imports `rosbags`: `$CLOTH_SIM_PYTHON` if set, else `.venv/bin/python` at
/// the root. None only under [`ALLOW_NO_PYTHON`]; otherwise a missing one fails the test.
pub fn python() -> Option<PathBuf> {
    let candidate = std::env::var_os("CLOTH_SIM_PYTHON")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| Some(root().join(".venv/bin/python")).filter(|p| p.exists()));
    let problem = match &candidate {
        None => "CLOTH_SIM_PYTHON is not set and there is no .venv/bin/python".to_string(),
        Some(py) => match Command::new(py).args(["-c", "import rosbags"]).output() {
            Ok(o) if o.status.success() => return candidate,
            Ok(o) => format!(
                "{} cannot import rosbags: {}",
                py.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(e) => format!("{} does not run: {e}", py.display()),
        },
    };
    if std::env::var(ALLOW_NO_PYTHON).is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED ({ALLOW_NO_PYTHON}=1): {problem}");
        return None;
    }
    panic!(
        "this test needs Python with rosbags: {problem}. Run launch_scripts/setup_python.sh, \
         or set {ALLOW_NO_PYTHON}=1 to skip it"
    );
}

/// `py tests/python/SCRIPT ARG`'s stdout as JSON; the test fails with the script's stderr when
/// it exits non-zero.
pub fn python_json(py: &Path, script: &str, arg: &Path) -> serde_json::Value {
    let out = Command::new(py)
        .arg(root().join("tests/python").join(script))
        .arg(arg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script} {} failed:\n{}",
        arg.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
