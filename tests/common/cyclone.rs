//! What the DDS tests share: the Cyclone DDS peer's interpreter and
//! loopback configuration, `hexnav run` on a domain, children reaped and
//! their output captured.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub fn required() -> bool {
    std::env::var("HEXNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1")
}

/// Skips (returns `None` with a note) or, under HEXNAV_REQUIRE_PYTHON=1, fails.
pub fn unavailable<T>(why: &str) -> Option<T> {
    if required() {
        panic!("HEXNAV_REQUIRE_PYTHON=1 but {why}");
    }
    eprintln!("skipped: {why}");
    None
}

/// The interpreter named by HEXNAV_PYTHON, if it has `cyclonedds`.
pub fn python_with_cyclonedds() -> Option<PathBuf> {
    let python = match std::env::var_os("HEXNAV_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => return unavailable(
            "HEXNAV_PYTHON is not set (a Python with cyclonedds==11.0.1 runs the Cyclone DDS peer)",
        ),
    };
    let probe = Command::new(&python)
        .args(["-c", "import cyclonedds.domain"])
        .output();
    match probe {
        Ok(o) if o.status.success() => Some(python),
        Ok(o) => unavailable(&format!(
            "{} has no cyclonedds (pip install cyclonedds==11.0.1): {}",
            python.display(),
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or_default()
        )),
        Err(e) => unavailable(&format!("cannot run {}: {e}", python.display())),
    }
}

/// The loopback-only Cyclone configuration, as a `file://` URI.
pub fn cyclone_uri() -> Option<String> {
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/dds/cyclone-loopback.xml");
    match xml.canonicalize() {
        Ok(abs) => Some(format!("file://{}", abs.display())),
        Err(e) => unavailable(&format!(
            "no loopback Cyclone configuration at {} ({e}); Cyclone must not run without it",
            xml.display()
        )),
    }
}

/// A child's stdout and stderr, collected on threads so pipes never fill.
pub struct Captured {
    out: JoinHandle<String>,
    err: JoinHandle<String>,
}

pub fn capture(child: &mut Child) -> Captured {
    fn drain(mut r: impl Read + Send + 'static) -> JoinHandle<String> {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = r.read_to_end(&mut bytes);
            String::from_utf8_lossy(&bytes).into_owned()
        })
    }
    Captured {
        out: drain(child.stdout.take().expect("piped stdout")),
        err: drain(child.stderr.take().expect("piped stderr")),
    }
}

impl Captured {
    pub fn join(self) -> (String, String) {
        (
            self.out.join().unwrap_or_default(),
            self.err.join().unwrap_or_default(),
        )
    }
}

/// Kills the child (by its handle) if the test ends before it does.
pub struct Reaper(pub Option<Child>);

impl Reaper {
    pub fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("child")
    }

    /// Waits up to `limit` for the child to exit.
    pub fn wait_for(&mut self, limit: Duration) -> Option<ExitStatus> {
        let until = Instant::now() + limit;
        loop {
            if let Some(status) = self.child().try_wait().expect("try_wait") {
                self.0 = None;
                return Some(status);
            }
            if Instant::now() > until {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Reaper {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

pub fn xy(v: &serde_json::Value) -> (f64, f64) {
    let a = v.as_array().unwrap_or_else(|| panic!("not [x, y]: {v}"));
    (a[0].as_f64().unwrap(), a[1].as_f64().unwrap())
}

/// `hexnav run` for up to 60 s on `domain`, loopback only, with `env` set and
/// `extra` node arguments (after `--ros-args`).
pub fn hexnav_run(domain: &str, env: &[(&str, &str)], extra: &[&str]) -> Reaper {
    hexnav_run_args(domain, env, &[], extra)
}

/// [`hexnav_run`] with `own` arguments of `hexnav run` too.
pub fn hexnav_run_args(domain: &str, env: &[(&str, &str)], own: &[&str], extra: &[&str]) -> Reaper {
    let mut args = vec![
        "-v",
        "run",
        "--localhost-only",
        "--duration",
        "60",
        "--json",
    ];
    args.extend_from_slice(own);
    if !extra.is_empty() {
        args.push("--ros-args");
        args.extend_from_slice(extra);
    }
    let mut command = Command::new(env!("CARGO_BIN_EXE_hexnav"));
    command
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("ROS_DOMAIN_ID", domain)
        .env("ROS_LOCALHOST_ONLY", "1")
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    Reaper(Some(command.spawn().expect("start hexnav run")))
}

/// `tests/python/SCRIPT ARGS...` under `python` on `domain`, Cyclone set
/// to the loopback configuration `uri`, output piped.
pub fn python_peer(python: &Path, uri: &str, domain: &str, script: &str, args: &[&str]) -> Reaper {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    Reaper(Some(
        Command::new(python)
            .arg(repo.join("tests/python").join(script))
            .args(["--domain", domain])
            .args(args)
            .env("CYCLONEDDS_URI", uri)
            .env("ROS_DOMAIN_ID", domain)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {script}: {e}")),
    ))
}
