//! The study's demonstrations: their example scripts (built into the
//! binary, so `helmsman demo` works from any directory) and the simulated
//! rig they run against.
//!
//! A demonstration starts `hil-sim serve --scene NAME --out DIR`, which
//! opens a pseudo-terminal and prints `serial: /dev/pts/N`; the script then
//! runs through that port exactly as through a board's, and closing the
//! simulator's stdin makes it write its trajectory files and exit.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, ChildStdin, Command};

/// One demonstration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Demo {
    /// Its name, also the simulator's scene name.
    pub name: &'static str,
    /// What it shows, in a few words.
    pub title: &'static str,
    /// The gait script (`examples/NAME.toml`).
    pub script: &'static str,
}

/// Every demonstration, in the order of the physics brief §3.
pub const DEMOS: [Demo; 8] = [
    Demo {
        name: "switching",
        title: "bistable switching under By (YS) and Bx (XS) ramps",
        script: include_str!("../../examples/switching.toml"),
    },
    Demo {
        name: "crawl",
        title: "crawling in State [0] with By+Bz square waves",
        script: include_str!("../../examples/crawl.toml"),
    },
    Demo {
        name: "rotate",
        title: "rigid rotation in State [1] through one full turn",
        script: include_str!("../../examples/rotate.toml"),
    },
    Demo {
        name: "l-path",
        title: "the \"L\" path: crawl, switch, turn, switch back, crawl",
        script: include_str!("../../examples/l-path.toml"),
    },
    Demo {
        name: "swim",
        title: "amphibious: crawl into water, switch, swim both ways",
        script: include_str!("../../examples/swim.toml"),
    },
    Demo {
        name: "push",
        title: "energy release: the snap pushes a cylinder",
        script: include_str!("../../examples/push.toml"),
    },
    Demo {
        name: "stent",
        title: "recyclable stent: crawl in, deploy, retract, crawl out",
        script: include_str!("../../examples/stent.toml"),
    },
    Demo {
        name: "logic",
        title: "two-module logic: [00] -> [10] -> [11] -> [01] -> [00]",
        script: include_str!("../../examples/logic.toml"),
    },
];

/// The demonstration called `name`.
pub fn find(name: &str) -> Option<&'static Demo> {
    DEMOS.iter().find(|d| d.name == name)
}

/// Name of the simulator's executable.
pub const SIMULATOR: &str = "hil-sim";

/// Where the simulator is: next to the current executable first (as cargo
/// builds them), then on `PATH`.
pub fn find_simulator() -> Option<PathBuf> {
    let exe_name = format!("{SIMULATOR}{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join(&exe_name)));
    if let Some(p) = beside.filter(|p| p.is_file()) {
        return Some(p);
    }
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(&exe_name))
            .find(|p| p.is_file())
    })
}

/// Why the simulator could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// No `hil-sim` beside this executable or on `PATH`.
    #[error("the simulator `hil-sim` was not found next to this program or on PATH; build it with `cargo build -p helmsman-sim`")]
    NotFound,
    /// It could not be started.
    #[error("cannot start {path}: {reason}")]
    Spawn {
        /// The executable.
        path: String,
        /// What the OS said.
        reason: String,
    },
    /// It did not announce its serial port.
    #[error("the simulator did not print its serial port within {0:?}: {1}")]
    NoPort(Duration, String),
    /// It failed when asked to finish.
    #[error("the simulator failed: {0}")]
    Failed(String),
}

/// A running simulated rig.
pub struct Simulator {
    child: Child,
    stdin: Option<ChildStdin>,
    port: String,
    output: tokio::task::JoinHandle<Vec<String>>,
}

impl Simulator {
    /// Starts `exe serve --scene SCENE --out DIR` and waits for its port.
    pub async fn start(exe: &Path, scene: &str, out: &Path) -> Result<Simulator, SimError> {
        let mut child = Command::new(exe)
            .arg("serve")
            .arg("--stdin-stop")
            .arg("--scene")
            .arg(scene)
            .arg("--out")
            .arg(out)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .kill_on_drop(true)
            .spawn()
            .map_err(|e| SimError::Spawn {
                path: exe.display().to_string(),
                reason: e.to_string(),
            })?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().ok_or_else(|| SimError::Spawn {
            path: exe.display().to_string(),
            reason: "no stdout".into(),
        })?;
        let mut lines = BufReader::new(stdout).lines();
        let wait = Duration::from_secs(20);
        let mut seen = Vec::new();
        let port = tokio::time::timeout(wait, async {
            while let Ok(Some(line)) = lines.next_line().await {
                if let Some(p) = line.strip_prefix("serial:") {
                    return Some(p.trim().to_owned());
                }
                seen.push(line);
            }
            None
        })
        .await;
        let port = match port {
            Ok(Some(p)) => p,
            Ok(None) => {
                return Err(SimError::NoPort(
                    wait,
                    format!("it exited; output: {}", seen.join(" | ")),
                ))
            }
            Err(_) => return Err(SimError::NoPort(wait, "timed out".into())),
        };
        // Keep reading so the simulator never blocks on a full pipe; what it
        // prints after the port is shown when it finishes.
        let output = tokio::spawn(async move {
            let mut rest = seen;
            while let Ok(Some(line)) = lines.next_line().await {
                rest.push(line);
            }
            rest
        });
        Ok(Simulator {
            child,
            stdin,
            port,
            output,
        })
    }

    /// The pseudo-terminal the simulator serves.
    pub fn port(&self) -> &str {
        &self.port
    }

    /// Closes the simulator's stdin, which makes it write its files and
    /// exit, and waits for it. Returns what it printed.
    pub async fn finish(mut self, timeout: Duration) -> Result<Vec<String>, SimError> {
        drop(self.stdin.take());
        let status = match tokio::time::timeout(timeout, self.child.wait()).await {
            Ok(Ok(s)) => s,
            Ok(Err(e)) => return Err(SimError::Failed(e.to_string())),
            Err(_) => {
                let _ = self.child.kill().await;
                return Err(SimError::Failed(format!(
                    "it did not exit within {timeout:?} after its input closed"
                )));
            }
        };
        let output = self.output.await.unwrap_or_default();
        if status.success() {
            Ok(output)
        } else {
            Err(SimError::Failed(format!(
                "exited with {status}; output: {}",
                output.join(" | ")
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_demo_script_is_valid_and_short() {
        for d in DEMOS {
            let p = crate::gait::parse_str(d.script, d.name)
                .unwrap_or_else(|e| panic!("{}: {e}", d.name));
            assert_eq!(p.name, d.name);
            let t = p.duration_s();
            assert!((4.0..=20.0).contains(&t), "{}: {t} s", d.name);
        }
        assert!(find("l-path").is_some() && find("nope").is_none());
    }
}
