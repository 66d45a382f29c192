//! Helpers for whole-cell tests: start Glint nodes as child processes on a free
//! loopback port, and kill them when the test ends.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use glint_shared::config::CellConfig;

pub mod watched;

/// Every await in these tests is bounded by this.
pub const STEP: Duration = Duration::from_secs(30);

/// Child processes that are killed on drop.
#[derive(Debug, Default)]
pub struct Procs(pub Vec<Child>);

impl Drop for Procs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The repository's committed `cell.toml`.
pub fn cell_toml() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cell.toml")
}

/// The committed `cell.toml` as `glint --config` reads it (its paths anchored beside it).
pub fn checkout_config() -> CellConfig {
    let path = cell_toml();
    let mut cfg = CellConfig::load(&path).expect("cell.toml");
    cfg.anchor(path.parent().expect("the repository"));
    cfg
}

/// The committed `cell.toml`'s text with its model paths made absolute, for a test that
/// writes its own variant of the config elsewhere.
pub fn cell_toml_text_anywhere() -> String {
    let repo = cell_toml().parent().expect("the repository").to_path_buf();
    let text = std::fs::read_to_string(cell_toml()).expect("cell.toml");
    text.replace("= \"models/", &format!("= \"{}/models/", repo.display()))
}

/// The real PrimeSense frames: `GLINT_REAL_FRAMES`, else beside the repository.
pub fn real_frames() -> PathBuf {
    std::env::var_os("GLINT_REAL_FRAMES")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/real-primesense"))
}

/// The default config on a fresh loopback port, with a unique cell id.
pub fn test_config(cell: &str) -> CellConfig {
    let mut cfg = checkout_config();
    let port = glint_experiments::cell::free_loopback_port().expect("free port");
    cfg.zenoh.router = format!("tcp/127.0.0.1:{port}");
    cfg.cell.id = cell.to_string();
    cfg.zenoh.query_timeout_ms = 20_000;
    cfg
}

/// Spawns `glint-cell <args>` for `cfg` (its router and cell id on the command line).
pub fn spawn(bin: &str, cfg: &CellConfig, args: &[&str]) -> Child {
    Command::new(bin)
        .arg("--config")
        .arg(cell_toml())
        .args(["--router", &cfg.zenoh.router, "--cell", &cfg.cell.id])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn glint-cell")
}

/// Local addresses of the TCP sockets a process is listening on (Linux: /proc).
pub fn listening_addresses(pid: u32) -> Vec<String> {
    let mut inodes = Vec::new();
    if let Ok(rd) = std::fs::read_dir(format!("/proc/{pid}/fd")) {
        for e in rd.flatten() {
            if let Ok(t) = std::fs::read_link(e.path()) {
                let t = t.to_string_lossy().to_string();
                if let Some(i) = t.strip_prefix("socket:[").and_then(|s| s.strip_suffix(']')) {
                    inodes.push(i.to_string());
                }
            }
        }
    }
    let mut out = Vec::new();
    for (file, v6) in [("tcp", false), ("tcp6", true)] {
        let Ok(text) = std::fs::read_to_string(format!("/proc/{pid}/net/{file}")) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() > 9 && f[3] == "0A" && inodes.iter().any(|i| i == f[9]) {
                out.push(decode_addr(f[1], v6));
            }
        }
    }
    out
}

fn decode_addr(hex: &str, v6: bool) -> String {
    let (ip, port) = hex.split_once(':').unwrap_or((hex, "0"));
    let port = u16::from_str_radix(port, 16).unwrap_or(0);
    if !v6 {
        let n = u32::from_str_radix(ip, 16).unwrap_or(0).to_le_bytes();
        format!("{}.{}.{}.{}:{port}", n[0], n[1], n[2], n[3])
    } else {
        format!("[{ip}]:{port}")
    }
}

/// The kind and message of an error reply (panics on any other error).
pub fn remote_kind(e: &glint_shared::BusError) -> (glint_shared::msg::ErrorKind, String) {
    match e {
        glint_shared::BusError::Remote { kind, message, .. } => (*kind, message.clone()),
        other => panic!("expected an error reply, got {other}"),
    }
}

/// Helpers for tests of `glint experiment run` as a process.
pub mod runner {
    use std::path::{Path, PathBuf};
    use std::process::{Child, Command, Stdio};
    use std::time::{Duration, Instant};

    use glint_experiments::runner::store::{AttemptRow, Store};

    /// A test's temporary folder: removed when dropped, kept (and its path printed) when
    /// the test is failing, so that its logs and databases can be read.
    #[derive(Debug)]
    pub struct TempDir(PathBuf);

    impl std::ops::Deref for TempDir {
        type Target = Path;
        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl AsRef<Path> for TempDir {
        fn as_ref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            if std::thread::panicking() {
                eprintln!("kept the failing test's folder {}", self.0.display());
            } else {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    /// A fresh temporary folder for one test (`glint-<what>-<pid>` in the system's).
    pub fn temp_dir(what: &str) -> TempDir {
        let d = std::env::temp_dir().join(format!("glint-{what}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        TempDir(d)
    }

    /// `bin --config cell.toml <args>`, quiet.
    pub fn glint(bin: &str, args: &[&str]) -> Child {
        Command::new(bin)
            .arg("--config")
            .arg(super::cell_toml())
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn glint")
    }

    /// Waits (at most 120 s) until `glint cell status` through `router` shows the camera,
    /// perception, planner and arm of `cell` alive (`cfg`: the config file to pass).
    pub fn wait_live(bin: &str, cfg: &Path, router: &str, cell: &str) {
        let t0 = Instant::now();
        loop {
            let out = Command::new(bin)
                .arg("--config")
                .arg(cfg)
                .args(["--router", router, "--cell", cell, "cell", "status"])
                .output()
                .expect("glint cell status");
            let text = String::from_utf8_lossy(&out.stdout).to_string();
            let up = ["camera", "perception", "planner", "arm"]
                .iter()
                .all(|n| text.lines().any(|l| l.starts_with(n) && l.ends_with("alive")));
            if up {
                return;
            }
            assert!(t0.elapsed() < Duration::from_secs(120), "cell {cell} not live through {router} in 120 s: {text}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Waits (at most 600 s) for `c` to exit with success.
    pub fn wait_ok(mut c: Child, what: &str) {
        let t0 = Instant::now();
        loop {
            if let Some(s) = c.try_wait().expect("wait") {
                assert!(s.success(), "{what} failed: {s}");
                return;
            }
            assert!(t0.elapsed() < Duration::from_secs(600), "{what} did not finish in 600 s");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Attempts recorded so far (0 while the database does not exist yet).
    pub fn count(db: &Path) -> usize {
        Store::open_read(db).ok().and_then(|(s, _)| s.count().ok()).unwrap_or(0)
    }

    /// Waits (at most 300 s) until `db` holds `n` attempts.
    pub fn wait_for_attempts(db: &Path, n: usize) {
        let t0 = Instant::now();
        while count(db) < n {
            assert!(t0.elapsed() < Duration::from_secs(300), "no progress: {} of {n} attempts", count(db));
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Every recorded attempt.
    pub fn rows(db: &Path) -> Vec<AttemptRow> {
        let (s, _) = Store::open_read(db).expect("database");
        s.attempts().expect("rows")
    }

    /// The rows without the cell and the wall times (what the seeds decide).
    pub fn outcomes(db: &Path) -> Vec<AttemptRow> {
        rows(db).iter().map(AttemptRow::outcome_only).collect()
    }

    /// A small fc-gqcnn clutter experiment file with the paper's stop rule (3 consecutive
    /// failures): `trials` of `objects` from `set`, at most `max_attempts` per trial, the
    /// paper's random crops (`crops`) or argmax, and `extra` lines appended (timeouts).
    #[derive(Debug)]
    pub struct Clutter<'a> {
        pub name: &'a str,
        pub set: &'a str,
        pub trials: u32,
        pub seed: u64,
        pub objects: u32,
        pub max_attempts: u32,
        pub crops: bool,
        pub extra: &'a str,
    }

    impl Clutter<'_> {
        pub fn text(&self) -> String {
            let policy = if self.crops {
                "name = \"random-crop\"\ncrop_side_m = 0.2\nthreshold = 0.4\nmax_crops = 50"
            } else {
                "name = \"argmax\""
            };
            format!(
                "name = {:?}\nprotocol = \"clutter\"\nmethods = [\"fc-gqcnn\"]\nsets = [{:?}]\ntrials = {}\nseed = {}\n\
                 [policy]\n{policy}\n[clutter]\nobjects = {}\nconsecutive_failures = 3\nmax_attempts = {}\n{}",
                self.name, self.set, self.trials, self.seed, self.objects, self.max_attempts, self.extra
            )
        }
    }

    /// A free loopback endpoint.
    pub fn endpoint() -> String {
        format!("tcp/127.0.0.1:{}", glint_experiments::cell::free_loopback_port().expect("port"))
    }

    #[cfg(test)]
    mod tests {
        use super::temp_dir;

        #[test]
        fn a_passing_tests_folder_goes_and_a_failing_ones_stays() {
            let d = temp_dir("tempdir-passing");
            std::fs::write(d.join("f"), b"x").expect("write");
            let path = d.to_path_buf();
            drop(d);
            assert!(!path.exists(), "{} removed", path.display());

            let d = temp_dir("tempdir-failing");
            let failing = d.to_path_buf();
            let unwound = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let _d = d;
                panic!("the test fails");
            }));
            assert!(unwound.is_err());
            assert!(failing.is_dir(), "{} kept", failing.display());
            std::fs::remove_dir_all(&failing).expect("clean up");
        }
    }
}
