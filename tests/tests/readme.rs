//! The README test: every shell command of `README.md` and of `docs/*.md`
//! runs as written, in a clean copy of the repository, against a simulated
//! rig, with the binaries installed the way the README says.
//!
//! The rules, which the README states next to its blocks:
//!
//! - **Which commands.** Every line of every fenced block whose info string
//!   starts with `sh` (a trailing `\` joins the next line; lines that start
//!   with `#` are comments). A block fenced ` ```sh ignore ` is not run: it
//!   holds commands that need a board, run for more than a minute or two
//!   (the release demo, the whole test suite, long fuzzing or benches), or
//!   fetch from the network; the program each of them starts must still
//!   exist (a script in the copy, or a program on `PATH`). A fenced block
//!   with no info string whose first line looks like a command (`$ `,
//!   `cargo`, `helmsman`, `hil-sim`, `scripts/...`) fails the test: it must
//!   say `sh`, `sh ignore`, or `text`, so that no command escapes.
//! - **Where.** A copy of the files git tracks (a clean clone of the work
//!   tree: nothing built, nothing untracked), in document order, README.md
//!   first, then docs/*.md by name; each line in its own `bash -o pipefail
//!   -c`, from the copy's root (a `cd DIR` line moves the following lines
//!   of its block), with standard input closed.
//! - **Installed binaries.** `cargo install` puts them into a fresh,
//!   temporary root (`CARGO_INSTALL_ROOT`, the `bin` a fresh `CARGO_HOME`
//!   would have), whose `bin` is first on `PATH`; every other directory of
//!   `PATH` that holds a `helmsman` or `hil-sim` is dropped, so only what
//!   the README installs is found. Every `cargo install` is given `--debug`
//!   (the release build would take minutes of the suite for nothing the
//!   test checks). Every cargo command builds in a target directory of
//!   the test's own, `<target>/readme-cargo` (`CARGO_TARGET_DIR`), kept
//!   from one run to the next: cargo names a workspace crate's artifacts
//!   by its path inside the workspace, so sharing this build's directory
//!   would let the copy's builds stand in for the work tree's.
//! - **The rig.** In a block that names `/dev/ttyACM0`, the installed
//!   `hil-sim serve` (default scene) is started before the first such line,
//!   with its standard input held open (it stops at end of input), and
//!   `/dev/ttyACM0` is replaced by its pseudo-terminal; one rig serves the
//!   whole block, as one board would.
//! - **Passing.** A line passes when it exits with status 0 within
//!   [`LIMIT`] ([`CARGO_LIMIT`] for a cargo command, which may build). A
//!   line that says `until Ctrl-C` must still be running after [`HOLD`];
//!   it is then sent SIGINT (its process group, as a terminal does) and
//!   must exit within [`LIMIT`] with status 0, since Ctrl-C is how it is
//!   meant to end (a hold that ends by itself, or an interrupted command's
//!   130, fails). A `cargo test` line must report at least
//!   one passed test, so a renamed test cannot pass as zero tests. An
//!   unknown flag or subcommand exits non-zero, so it fails the line.

mod common;

use std::ffi::OsString;
use std::io::{BufRead as _, BufReader};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;

/// How long a line may run (one that holds until Ctrl-C: how long it may
/// take to stop after SIGINT).
const LIMIT: Duration = Duration::from_secs(120);
/// How long a cargo line may run: it may build.
const CARGO_LIMIT: Duration = Duration::from_secs(900);
/// How long a line that holds until Ctrl-C must hold before it gets SIGINT.
const HOLD: Duration = Duration::from_secs(2);
/// The board's port in the text, replaced by the simulated rig's.
const BOARD_PORT: &str = "/dev/ttyACM0";

#[test]
fn every_command_of_the_readme_and_the_docs_runs_as_written() {
    let started = Instant::now();
    let repo = common::repo();
    let target = target_dir();
    let work = target.join("readme-test");
    let _ = std::fs::remove_dir_all(&work);
    let clone = work.join("clone");
    let cargo_home = work.join("cargo-home");
    copy_tracked(&repo, &clone);

    let mut files = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(clone.join("docs"))
        .expect("read docs/")
        .map(|e| e.expect("docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| {
            p.strip_prefix(&clone)
                .expect("under the copy")
                .to_path_buf()
        })
        .collect();
    docs.sort();
    files.extend(docs);

    let mut blocks = Vec::new();
    let mut untagged = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(clone.join(file))
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", file.display()));
        let (found, bad) = command_blocks(&file.display().to_string(), &text);
        blocks.extend(found);
        untagged.extend(bad);
    }
    assert!(
        untagged.is_empty(),
        "fenced blocks without an info string hold commands; fence them ```sh (run by this test), \
         ```sh ignore (not run) or ```text:\n{}",
        untagged.join("\n")
    );

    let env = Env::new(&cargo_home, &target.join("readme-cargo"));
    let (mut ran, mut skipped) = (0, 0);
    for block in &blocks {
        let mut cwd = clone.clone();
        let mut rig: Option<Rig> = None;
        for line in block.lines() {
            let at = format!("{}:{}", block.file, line.number);
            if let Some(dir) = line.text.strip_prefix("cd ") {
                cwd = cwd.join(dir.trim());
                assert!(cwd.is_dir(), "{at}: `{}`: no such directory", line.text);
                continue;
            }
            if block.ignore {
                env.program_exists(&cwd, &line.text)
                    .unwrap_or_else(|e| panic!("{at}: `{}` (not run): {e}", line.text));
                println!("not run         {at}  {}", line.text);
                skipped += 1;
                continue;
            }
            let mut command = line.text.clone();
            if command.contains(BOARD_PORT) {
                if rig.is_none() {
                    rig = Some(Rig::serve(&env.bin.join("hil-sim")).unwrap_or_else(|e| {
                        panic!("{at}: cannot start the simulated rig for {BOARD_PORT}: {e}")
                    }));
                }
                let port = &rig.as_ref().expect("started").port;
                command = command.replace(BOARD_PORT, port);
            }
            let words = program_words(&line.text);
            if words.first() == Some(&"cargo") && words.get(1) == Some(&"install") {
                command = command.replacen("cargo install", "cargo install --debug", 1);
            }
            let limit = if words.first() == Some(&"cargo") {
                CARGO_LIMIT
            } else {
                LIMIT
            };
            let hold = line.text.contains("until Ctrl-C");
            let t = Instant::now();
            let outcome = env.run(&cwd, &command, limit, hold.then_some(HOLD));
            let context = |why: &str, output: &str| {
                let rig_log = rig.as_ref().map(Rig::log).unwrap_or_default();
                format!(
                    "{at}: `{}` {why}\nran as: {command}\nin: {}\n--- its output ---\n{output}{}",
                    line.text,
                    cwd.display(),
                    if rig_log.is_empty() {
                        String::new()
                    } else {
                        format!("--- the simulated rig's output ---\n{rig_log}")
                    }
                )
            };
            let (status, output) = match outcome {
                Ok(done) => done,
                Err(e) => panic!("{}", context(&e, "")),
            };
            if !status.success() {
                let why = if hold {
                    format!("exited with {status} after SIGINT; expected status 0")
                } else {
                    format!("exited with {status}; expected status 0")
                };
                panic!("{}", context(&why, &output));
            }
            if words.first() == Some(&"cargo") && words.get(1) == Some(&"test") {
                let passed = passed_tests(&output);
                if passed == 0 {
                    panic!("{}", context("ran no test (was one renamed?)", &output));
                }
            }
            ran += 1;
            println!(
                "ran in {:>5.1} s  {at}  {}",
                t.elapsed().as_secs_f64(),
                line.text
            );
        }
        if let Some(rig) = rig {
            rig.finish()
                .unwrap_or_else(|e| panic!("{}:{}: {e}", block.file, block.start));
        }
    }
    println!(
        "{ran} commands ran, {skipped} not run, in {:.0} s",
        started.elapsed().as_secs_f64()
    );
    assert!(
        ran > 0 && blocks.iter().any(|b| b.file == "README.md" && !b.ignore),
        "README.md has no command block that runs: nothing was checked"
    );
}

/// The target directory this test was built in
/// (`<target>/<profile>/deps/<test>`).
fn target_dir() -> PathBuf {
    std::env::current_exe()
        .expect("test executable path")
        .ancestors()
        .nth(3)
        .expect("target directory")
        .to_path_buf()
}

/// Copies the files git tracks, as they are in the work tree, from `repo`
/// to `to`: what a clone of this work tree would hold.
fn copy_tracked(repo: &Path, to: &Path) {
    let out = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(repo)
        .output()
        .expect("run git ls-files (git is needed to know the tracked files)");
    assert!(
        out.status.success(),
        "git ls-files failed in {}: {}",
        repo.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let mut copied = 0;
    for name in out.stdout.split(|&b| b == 0).filter(|n| !n.is_empty()) {
        let name = Path::new(std::str::from_utf8(name).expect("UTF-8 path"));
        let from = repo.join(name);
        if !from.exists() {
            continue; // deleted in the work tree
        }
        let dest = to.join(name);
        std::fs::create_dir_all(dest.parent().expect("a file has a parent"))
            .expect("create a directory of the copy");
        std::fs::copy(&from, &dest).unwrap_or_else(|e| panic!("copy {}: {e}", from.display()));
        copied += 1;
    }
    assert!(copied > 0, "git tracks no file in {}", repo.display());
}

/// A fenced block of shell commands.
struct Block {
    /// The Markdown file, relative to the repository.
    file: String,
    /// The line of its opening fence.
    start: usize,
    /// Fenced ```` ```sh ignore ````: not run.
    ignore: bool,
    /// Its lines, numbered from 1 in the file.
    text: Vec<(usize, String)>,
}

/// One command of a block.
struct Line {
    /// Its first line in the file.
    number: usize,
    /// The command, continuation lines joined.
    text: String,
}

impl Block {
    /// The commands: blank and comment lines dropped, `\` continuations
    /// joined.
    fn lines(&self) -> Vec<Line> {
        let mut lines = Vec::new();
        let mut pending: Option<Line> = None;
        for (number, raw) in &self.text {
            let raw = raw.trim();
            let (part, continues) = match raw.strip_suffix('\\') {
                Some(p) => (p.trim_end(), true),
                None => (raw, false),
            };
            match &mut pending {
                Some(line) => {
                    line.text.push(' ');
                    line.text.push_str(part);
                }
                None if part.is_empty() || part.starts_with('#') => continue,
                None => {
                    pending = Some(Line {
                        number: *number,
                        text: part.to_string(),
                    })
                }
            }
            if !continues {
                lines.extend(pending.take());
            }
        }
        lines.extend(pending);
        lines
    }
}

/// The `sh` blocks of a Markdown file, and a message for each block with
/// no info string that looks like commands.
fn command_blocks(file: &str, text: &str) -> (Vec<Block>, Vec<String>) {
    let mut blocks = Vec::new();
    let mut untagged = Vec::new();
    // The open block's info string, and the block so far.
    let mut open: Option<(String, Block)> = None;
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let trimmed = line.trim();
        let Some((_, block)) = &mut open else {
            if let Some(info) = trimmed.strip_prefix("```") {
                let block = Block {
                    file: file.to_string(),
                    start: number,
                    ignore: false,
                    text: Vec::new(),
                };
                open = Some((info.trim().to_string(), block));
            }
            continue;
        };
        if trimmed != "```" {
            block.text.push((number, line.to_string()));
            continue;
        }
        let Some((info, mut block)) = open.take() else {
            continue;
        };
        let mut words = info.split_whitespace();
        match words.next() {
            Some("sh") => {
                block.ignore = words.any(|w| w == "ignore");
                blocks.push(block);
            }
            None => {
                let first = block.text.iter().find(|(_, l)| !l.trim().is_empty());
                if let Some((n, first)) = first.filter(|(_, l)| looks_like_a_command(l)) {
                    untagged.push(format!("{file}:{n}: {}", first.trim()));
                }
            }
            Some(_) => {}
        }
    }
    (blocks, untagged)
}

/// Whether a line of an untagged block reads as a shell command.
fn looks_like_a_command(line: &str) -> bool {
    let line = line.trim();
    if line.starts_with("$ ") {
        return true;
    }
    match program_words(line).first() {
        Some(&program) => {
            ["cargo", "helmsman", "hil-sim", "cd", "rustup"].contains(&program)
                || program.starts_with("scripts/")
        }
        None => false,
    }
}

/// The words of a command from its program on: leading `NAME=value`
/// assignments dropped.
fn program_words(command: &str) -> Vec<&str> {
    command
        .split_whitespace()
        .skip_while(|w| {
            w.split_once('=').is_some_and(|(name, _)| {
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            })
        })
        .collect()
}

/// The sum of `N passed` over the `test result:` lines of cargo test.
fn passed_tests(output: &str) -> u64 {
    output
        .lines()
        .filter_map(|l| l.trim().strip_prefix("test result: "))
        .filter_map(|rest| {
            let words: Vec<&str> = rest.split_whitespace().collect();
            let i = words.iter().position(|w| w.starts_with("passed"))?;
            words.get(i.checked_sub(1)?)?.parse::<u64>().ok()
        })
        .sum()
}

/// The environment the commands run in.
struct Env {
    /// The installed binaries' directory.
    bin: PathBuf,
    /// The temporary install root.
    install_root: PathBuf,
    /// `PATH`: `bin` first, no other `helmsman` or `hil-sim`.
    path: OsString,
    /// The target directory of the commands' cargo builds.
    target: PathBuf,
}

impl Env {
    fn new(install_root: &Path, target: &Path) -> Env {
        let bin = install_root.join("bin");
        let inherited = std::env::var_os("PATH").unwrap_or_default();
        let kept = std::env::split_paths(&inherited)
            .filter(|d| !d.join("helmsman").exists() && !d.join("hil-sim").exists());
        let path = std::env::join_paths(std::iter::once(bin.clone()).chain(kept))
            .expect("PATH entries without ':'");
        Env {
            bin,
            install_root: install_root.to_path_buf(),
            path,
            target: target.to_path_buf(),
        }
    }

    /// A `bash -c` of `command` in `dir`, in a process group of its own.
    fn command(&self, dir: &Path, command: &str) -> Command {
        let mut c = Command::new("bash");
        c.args(["-o", "pipefail", "-c", command])
            .current_dir(dir)
            .env("PATH", &self.path)
            .env("CARGO_INSTALL_ROOT", &self.install_root)
            .env("CARGO_TARGET_DIR", &self.target)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        c
    }

    /// Runs `command` in `dir`: to its end within `limit`, or, with `hold`,
    /// held that long and then stopped with SIGINT. Its status and its
    /// output (standard output, then standard error).
    fn run(
        &self,
        dir: &Path,
        command: &str,
        limit: Duration,
        hold: Option<Duration>,
    ) -> Result<(ExitStatus, String), String> {
        let mut child = self
            .command(dir, command)
            .spawn()
            .map_err(|e| format!("cannot start bash: {e}"))?;
        let group = Pid::from_raw(child.id() as i32);
        let stdout = collect(child.stdout.take());
        let stderr = collect(child.stderr.take());
        let output = |stdout: thread::JoinHandle<String>, stderr: thread::JoinHandle<String>| {
            format!(
                "{}{}",
                stdout.join().unwrap_or_default(),
                stderr.join().unwrap_or_default()
            )
        };
        if let Some(hold) = hold {
            if let Some(status) = wait(&mut child, hold) {
                return Err(format!(
                    "was to hold until Ctrl-C but exited after {:.1} s with {status}:\n{}",
                    hold.as_secs_f64(),
                    output(stdout, stderr)
                ));
            }
            killpg(group, Signal::SIGINT).map_err(|e| format!("cannot send SIGINT: {e}"))?;
        }
        match wait(&mut child, limit) {
            Some(status) => Ok((status, output(stdout, stderr))),
            None => {
                let _ = killpg(group, Signal::SIGKILL);
                let _ = child.wait();
                Err(format!(
                    "did not exit within {limit:?}{}:\n{}",
                    if hold.is_some() { " of SIGINT" } else { "" },
                    output(stdout, stderr)
                ))
            }
        }
    }

    /// Whether the program `command` starts exists: a path (relative to
    /// `dir`) to an executable file, or a name found on `PATH`.
    fn program_exists(&self, dir: &Path, command: &str) -> Result<(), String> {
        let program = *program_words(command)
            .first()
            .ok_or_else(|| "no program".to_string())?;
        let found = if program.contains('/') {
            is_executable(&dir.join(program))
        } else {
            std::env::split_paths(&self.path).any(|d| is_executable(&d.join(program)))
        };
        if found {
            Ok(())
        } else {
            Err(format!("its program `{program}` does not exist"))
        }
    }
}

/// Whether `path` is a file with an execute bit.
fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt as _;
    path.metadata()
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Reads a stream to its end on a thread (so that the child never blocks on
/// a full pipe).
fn collect(stream: Option<impl std::io::Read + Send + 'static>) -> thread::JoinHandle<String> {
    thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(mut s) = stream {
            let _ = s.read_to_end(&mut bytes);
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

/// Waits up to `limit` for `child` to exit.
fn wait(child: &mut Child, limit: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + limit;
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        if Instant::now() >= deadline {
            return None;
        }
        thread::sleep(Duration::from_millis(20));
    }
}

/// How long the simulated rig may take to name its pty, and to exit.
const RIG_TIMEOUT: Duration = Duration::from_secs(20);

/// The installed `hil-sim serve`, standing in for the board.
struct Rig {
    child: Child,
    stdin: Option<ChildStdin>,
    port: String,
    log: std::sync::Arc<std::sync::Mutex<String>>,
}

impl Rig {
    /// Starts `hil_sim serve` with its standard input held open and waits
    /// for the line that names its port.
    fn serve(hil_sim: &Path) -> Result<Rig, String> {
        let mut child = Command::new(hil_sim)
            .arg("serve")
            .arg("--stdin-stop")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                format!(
                    "cannot start {} ({e}): does a block before this one install hil-sim?",
                    hil_sim.display()
                )
            })?;
        let stdin = child.stdin.take();
        let log = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let (found, port) = mpsc::channel();
        let streams: [Option<Box<dyn std::io::Read + Send>>; 2] = [
            child.stdout.take().map(|s| Box::new(s) as _),
            child.stderr.take().map(|s| Box::new(s) as _),
        ];
        for stream in streams.into_iter().flatten() {
            let (log, found) = (log.clone(), found.clone());
            thread::spawn(move || {
                for line in BufReader::new(stream).lines() {
                    let Ok(line) = line else { break };
                    if let Some(p) = line.strip_prefix("serial: ") {
                        let _ = found.send(p.trim().to_string());
                    }
                    if let Ok(mut log) = log.lock() {
                        log.push_str(&line);
                        log.push('\n');
                    }
                }
            });
        }
        drop(found);
        let mut rig = Rig {
            child,
            stdin,
            port: String::new(),
            log,
        };
        match port.recv_timeout(RIG_TIMEOUT) {
            Ok(p) => {
                rig.port = p;
                Ok(rig)
            }
            Err(_) => Err(format!(
                "hil-sim serve named no pty within {RIG_TIMEOUT:?}; it printed:\n{}",
                rig.log()
            )),
        }
    }

    /// What it printed so far.
    fn log(&self) -> String {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Ends it as a user does (end of its input) and checks it exits cleanly.
    fn finish(mut self) -> Result<(), String> {
        drop(self.stdin.take());
        match wait(&mut self.child, RIG_TIMEOUT) {
            Some(status) if status.success() => Ok(()),
            Some(status) => Err(format!(
                "the simulated rig exited with {status}:\n{}",
                self.log()
            )),
            None => Err(format!(
                "the simulated rig did not exit within {RIG_TIMEOUT:?} of the end of its input"
            )),
        }
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        if self.stdin.is_some() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

#[test]
fn the_block_parser_finds_commands_joins_continuations_and_flags_untagged_ones() {
    let text =
        "intro\n```sh\nhelmsman check a.toml   # check\n\n# a comment\ncargo run \\\n  -p x\n```\n\
                ```sh ignore\nscripts/test\n```\n```\ncargo test\n```\n```\nCOBS( raw ) 00\n```\n\
                ```toml\nname = 1\n```\n";
    let (blocks, untagged) = command_blocks("X.md", text);
    assert_eq!(blocks.len(), 2);
    assert!(!blocks[0].ignore && blocks[1].ignore);
    let lines = blocks[0].lines();
    let texts: Vec<&str> = lines.iter().map(|l| l.text.as_str()).collect();
    assert_eq!(texts, ["helmsman check a.toml   # check", "cargo run -p x"]);
    assert_eq!((lines[0].number, lines[1].number), (3, 6));
    assert_eq!(untagged, ["X.md:13: cargo test"]);
    assert_eq!(
        program_words("PROPTEST_CASES=10 cargo test"),
        ["cargo", "test"]
    );
    assert_eq!(
        passed_tests("test result: ok. 0 passed; 0 failed\ntest result: ok. 3 passed; 1 ignored"),
        3
    );
}
