//! Child `glint` processes a test watches: their output lines collected as they come,
//! stopped with Ctrl-C as a user would, killed when the test ends however it ends.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A `glint` process whose stdout and stderr lines are collected as they come.
#[derive(Debug)]
pub struct Watched {
    pub child: Child,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Watched {
    /// `bin --config cell.toml <args>` with `GLINT_LOG=log`.
    pub fn spawn(bin: &str, args: &[&str], log: &str) -> Self {
        let mut child = Command::new(bin)
            .arg("--config")
            .arg(crate::cell_toml())
            .args(args)
            .env("GLINT_LOG", log)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn glint");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let out: Box<dyn std::io::Read + Send> = Box::new(child.stdout.take().expect("stdout"));
        let err: Box<dyn std::io::Read + Send> = Box::new(child.stderr.take().expect("stderr"));
        for pipe in [out, err] {
            let l = lines.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    l.lock().expect("lines").push(line);
                }
            });
        }
        Self { child, lines }
    }

    /// Every line so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().expect("lines").clone()
    }

    /// Waits until a line contains `what`; panics with the lines after `within`.
    pub fn wait_for(&self, what: &str, within: Duration) {
        let t0 = Instant::now();
        while !self.lines().iter().any(|l| l.contains(what)) {
            assert!(t0.elapsed() < within, "no {what:?} in {within:?}: {:?}", self.lines());
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// Kills the process when the test ends, however it ends (no cell left behind by a panic).
#[derive(Debug)]
pub struct Reaped(pub Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Watched {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Ctrl-C, as a user stops a node.
pub fn interrupt(c: &Child) {
    let ok = Command::new("kill").args(["-INT", &c.id().to_string()]).status().expect("kill -INT");
    assert!(ok.success(), "kill -INT failed");
}
