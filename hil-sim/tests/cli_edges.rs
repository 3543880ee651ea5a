//! `hil-sim` at the edges of what a user gives it: outputs that cannot be
//! written are refused before any work, limits that keep a table or a run
//! sane, a reader that stops early, and messages a person can read.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn hil_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hil-sim"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hil-sim-edges-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `cmd`, which must be refused (exit status 1); its standard error.
fn refused(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    e
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A gait script of `n` one-millisecond steps at `y` (a value or a
/// placeholder).
fn steps(n: usize, y: &str) -> String {
    let mut text = String::from("name = \"many\"\n");
    for _ in 0..n {
        text.push_str(&format!("[[step]]\nduration = \"1 ms\"\ny = \"{y} mT\"\n"));
    }
    text
}

/// Without `--out`, a run writes to `out/run-SCENE` and a sweep to
/// `out/sweep-SCENE`; when that cannot be, the message names the default
/// directory and the flag that chooses another, not an `--out` the user
/// never gave.
#[test]
fn a_default_output_directory_that_cannot_be_is_named_as_the_default() {
    let dir = scratch("default-out");
    std::fs::write(dir.join("out"), "a file where out/ would be").unwrap();
    let run = hil_sim()
        .current_dir(&dir)
        .args(["run", "--scene", "crawl", "--gait"])
        .arg(repo("examples/crawl.toml"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    let e = stderr(&run);
    assert!(
        e.contains("the default output directory out/run-crawl: out is a file, not a directory (choose another with --out)"),
        "{e}"
    );
    assert!(!e.contains("--out out/"), "{e}");
    let sweep = hil_sim()
        .current_dir(&dir)
        .args(["sweep", "--scene", "crawl", "--gait"])
        .arg(repo("examples/templates/crawl.toml"))
        .args(["--param", "frequency=2", "--param", "amplitude=10"])
        .output()
        .unwrap();
    assert!(!sweep.status.success());
    let e = stderr(&sweep);
    assert!(
        e.contains("the default output directory out/sweep-crawl: out is a file, not a directory (choose another with --out)"),
        "{e}"
    );
}

#[test]
fn an_out_that_is_a_file_is_refused_before_serving_or_running() {
    let dir = scratch("out-file");
    let file = dir.join("taken.toml");
    std::fs::write(&file, "kept").unwrap();
    let serve = hil_sim()
        .args(["serve", "--for", "20", "--out"])
        .arg(&file)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!serve.status.success());
    let e = stderr(&serve);
    assert!(
        e.contains(&format!(
            "--out {}: is a file, not a directory",
            file.display()
        )),
        "{e}"
    );
    assert!(!stdout(&serve).contains("serial:"), "it served");
    let below = hil_sim()
        .args(["serve", "--for", "20", "--out"])
        .arg(file.join("sub"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(stderr(&below).contains(&format!("{} is a file", file.display())));
    let run = hil_sim()
        .args(["run", "--scene", "crawl", "--gait"])
        .arg(repo("examples/crawl.toml"))
        .arg("--out")
        .arg(&file)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(
        stderr(&run).contains("is a file, not a directory"),
        "{}",
        stderr(&run)
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "kept");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_energy_step_too_fine_is_refused_with_its_bound() {
    for step in ["1e-300", "1e-7", "0", "-1"] {
        let o = hil_sim()
            .args(["energy", "--step-deg", step])
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{step}: {e}");
        assert!(
            e.contains("--step-deg must lie in [0.001, 90]"),
            "{step}: {e}"
        );
        assert!(!e.contains("panicked"), "{step}: {e}");
    }
    let o = hil_sim().args(["energy", "--lt=-1"]).output().unwrap();
    assert!(
        stderr(&o).contains("--lt must be positive, got -1\n"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_reader_that_stops_early_ends_the_program_quietly() {
    for args in [
        &["scenes"][..],
        &["coil"],
        &["energy"],
        &["energy", "--json"],
        &["field", "--current", "1,1,1", "--at", "0,0,0"],
    ] {
        // A pipe whose reader is already gone: the first line fails.
        let (read, write) = nix::unistd::pipe().unwrap();
        drop(read);
        let o = hil_sim()
            .args(args)
            .stdout(Stdio::from(write))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert_eq!(stderr(&o), "", "{args:?}");
    }
}

#[test]
fn a_scene_parse_error_is_printed_once() {
    let o = hil_sim()
        .args(["run", "--scene"])
        .arg(repo("examples/crawl.toml"))
        .arg("--gait")
        .arg(repo("examples/crawl.toml"))
        .output()
        .unwrap();
    let e = stderr(&o);
    assert!(!o.status.success());
    assert_eq!(e.matches("unknown field `heading`").count(), 1, "{e}");
}

#[test]
fn a_program_over_the_device_capacity_is_refused_in_words() {
    let dir = scratch("capacity");
    let gait = dir.join("long.toml");
    std::fs::write(&gait, steps(1025, "1")).unwrap();
    let o = hil_sim()
        .args(["run", "--scene", "crawl", "--gait"])
        .arg(&gait)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(
        e.contains("program too large: the device stores at most 1024 segments"),
        "{e}"
    );
    assert!(!e.contains("ProgramTooLarge"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_served_scene_name_is_printed_with_its_control_characters_escaped() {
    let dir = scratch("ctrl");
    let scene = dir.join("ctrl.toml");
    std::fs::write(&scene, "name = \"\\u001b[2Jx\"\n").unwrap();
    let o = hil_sim()
        .args(["serve", "--for", "0.2", "--scene"])
        .arg(&scene)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("scene: \\u{1b}[2Jx\n"), "{out}");
    assert!(!out.contains('\u{1b}'), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_name_with_control_characters_and_separators_is_escaped_and_kept_in_its_directory() {
    let dir = scratch("ctrl-run");
    std::fs::write(dir.join("gait.toml"), steps(10, "1")).unwrap();
    std::fs::write(dir.join("scene.toml"), "name = \"a\\u001b[2J/../\\nb\"\n").unwrap();
    let o = hil_sim()
        .args(["run", "--scene", "scene.toml", "--gait", "gait.toml"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // The default directory is one component below out/, not the name's
    // path, and nothing is written outside it.
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&dir), ["gait.toml", "out", "scene.toml"]);
    assert_eq!(names(&dir.join("out")), ["run-a_[2J_..__b"]);
    let out = stdout(&o);
    assert!(out.contains("wrote out/run-a_[2J_..__b/coils.csv"), "{out}");
    assert!(!out.contains('\u{1b}'), "{out}");

    // An invalid scene's message shows the name escaped, on one line.
    std::fs::write(
        dir.join("bad.toml"),
        "name = \"a\\u001b[2J\\nb\"\nmodels = [\"friction\"]\n",
    )
    .unwrap();
    let e = refused(
        hil_sim()
            .args(["run", "--scene", "bad.toml", "--gait", "gait.toml"])
            .current_dir(&dir),
    );
    assert!(
        e.contains("invalid scene `a\\u{1b}[2J\\nb`: model `Friction` needs model `robot`"),
        "{e}"
    );
    assert!(!e.contains('\u{1b}') && e.lines().count() == 1, "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_negative_number_is_refused_by_its_range_not_taken_for_a_flag() {
    let dir = scratch("negative");
    let gait = dir.join("gait.toml");
    std::fs::write(&gait, steps(10, "1")).unwrap();
    let template = dir.join("template.toml");
    std::fs::write(&template, steps(10, "{a}")).unwrap();
    let run = |args: &[&str], gait: &Path| {
        hil_sim()
            .args(args)
            .arg("--gait")
            .arg(gait)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap()
    };
    for (args, gait, says) in [
        (
            &["run", "--scene", "coil-only", "--settle-s", "-1"][..],
            &gait,
            "--settle-s must be between 0 and 3600 s, got -1\n",
        ),
        (
            &[
                "sweep",
                "--scene",
                "coil-only",
                "--param",
                "a=1",
                "--settle-s",
                "-1",
            ],
            &template,
            "--settle-s must be between 0 and 3600 s, got -1\n",
        ),
        (
            &[
                "sweep",
                "--scene",
                "coil-only",
                "--param",
                "a=1",
                "--jobs",
                "-2",
            ],
            &template,
            "invalid value '-2' for '--jobs <JOBS>'",
        ),
    ] {
        let o = run(args, gait);
        let e = stderr(&o);
        assert!(!o.status.success(), "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!e.contains("unexpected argument"), "{args:?}: {e}");
        assert!(!dir.join("out").exists(), "{args:?} wrote its output");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_served_time_is_printed_as_a_number_not_hundreds_of_digits() {
    let o = hil_sim()
        .args(["serve", "--for", "1e-300"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("stops: after 1e-300 s, or on"), "{out}");
}

#[test]
fn a_program_longer_than_a_simulated_run_takes_is_refused_before_it_runs() {
    let dir = scratch("long");
    // Two hours: the device takes it, a simulated run does not.
    let two_hours = "name = \"long\"\n[[step]]\nduration = \"3600 s\"\ny = \"1 mT\"\n\
                     [[step]]\nduration = \"3600 s\"\ny = \"{a} mT\"\n";
    let gait = dir.join("long.toml");
    std::fs::write(&gait, two_hours.replace("{a}", "2")).unwrap();
    let template = dir.join("template.toml");
    std::fs::write(&template, two_hours).unwrap();
    let out = dir.join("out");
    let e = refused(
        hil_sim()
            .args(["run", "--scene", "coil-only", "--gait"])
            .arg(&gait)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains(&format!(
            "{}: the program lasts 7200 s, longer than the 3600 s a simulated run takes",
            gait.display()
        )),
        "{e}"
    );
    let e = refused(
        hil_sim()
            .args([
                "sweep",
                "--scene",
                "coil-only",
                "--param",
                "a=1,2",
                "--gait",
            ])
            .arg(&template)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("at a=1: ") && e.contains("the program lasts 7200 s"),
        "{e}"
    );
    assert!(!out.exists(), "wrote {}", out.display());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_output_file_that_is_a_directory_is_refused_before_anything_runs() {
    let dir = scratch("in-the-way");
    let gait = dir.join("gait.toml");
    std::fs::write(&gait, steps(10, "1")).unwrap();
    let template = dir.join("template.toml");
    std::fs::write(&template, steps(10, "{a}")).unwrap();
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("trajectory.csv")).unwrap();
    std::fs::create_dir_all(out.join("sweep.png")).unwrap();
    let e = refused(
        hil_sim()
            .args(["run", "--scene", "crawl", "--gait"])
            .arg(&gait)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains(&format!(
            "{} is a directory, where the file trajectory.csv is written",
            out.join("trajectory.csv").display()
        )),
        "{e}"
    );
    let e = refused(
        hil_sim()
            .args(["sweep", "--scene", "crawl", "--param", "a=1", "--gait"])
            .arg(&template)
            .arg("--out")
            .arg(&out),
    );
    assert!(e.contains("sweep.png is a directory"), "{e}");
    // Nothing was written beside what was in the way.
    let mut left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["sweep.png", "trajectory.csv"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_too_large_for_a_scene_or_a_gait_is_refused_without_being_read() {
    let dir = scratch("large");
    // Valid TOML past each limit: only its size is wrong.
    let pad = format!("#{}\n", "x".repeat(3 << 20));
    let gait = dir.join("gait.toml");
    std::fs::write(&gait, steps(10, "1")).unwrap();
    let template = dir.join("template.toml");
    std::fs::write(&template, steps(10, "{a}") + &pad).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, format!("name = \"big\"\n{pad}")).unwrap();
    let out = dir.join("out");
    let large_scene = format!(
        "cannot read scene file {}: it is larger than 1 MiB, more than any scene",
        scene.display()
    );
    let large_gait = format!(
        "{}:1:1: the file is larger than 2 MiB, more than any gait script",
        template.display()
    );
    let cases: [(Vec<&std::ffi::OsStr>, &String); 4] = [
        (
            vec![
                "run".as_ref(),
                "--scene".as_ref(),
                scene.as_os_str(),
                "--gait".as_ref(),
                gait.as_os_str(),
            ],
            &large_scene,
        ),
        (
            vec![
                "serve".as_ref(),
                "--for".as_ref(),
                "0.1".as_ref(),
                "--scene".as_ref(),
                scene.as_os_str(),
            ],
            &large_scene,
        ),
        (
            vec![
                "sweep".as_ref(),
                "--param".as_ref(),
                "a=1".as_ref(),
                "--scene".as_ref(),
                scene.as_os_str(),
                "--gait".as_ref(),
                template.as_os_str(),
            ],
            &large_scene,
        ),
        (
            vec![
                "sweep".as_ref(),
                "--param".as_ref(),
                "a=1".as_ref(),
                "--scene".as_ref(),
                "coil-only".as_ref(),
                "--gait".as_ref(),
                template.as_os_str(),
            ],
            &large_gait,
        ),
    ];
    for (args, says) in cases {
        let o = hil_sim()
            .args(&args)
            .arg("--out")
            .arg(&out)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains(says.as_str()), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A device fault cuts the program short: the run ends with an error that
/// says which fault and when, after writing what the rig did.
#[test]
fn a_fault_mid_program_ends_the_run_with_an_error_and_keeps_its_outputs() {
    let dir = scratch("fault");
    let gait = dir.join("hot.toml");
    // Every axis at its limit for five minutes heats the x coils past their
    // limit some minutes in.
    std::fs::write(
        &gait,
        "[[step]]\nduration = \"300 s\"\nx = \"30 mT\"\ny = \"-25 mT\"\nz = \"15 mT\"\n",
    )
    .unwrap();
    let out = dir.join("out");
    let e = refused(
        hil_sim()
            .args(["run", "--scene", "coil-only", "--gait"])
            .arg(&gait)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("device fault: coil over temperature on x at tick")
            && e.contains("the program was cut short there"),
        "{e}"
    );
    let coils = std::fs::read_to_string(out.join("coils.csv")).unwrap();
    assert!(
        coils.lines().count() > 1000,
        "{} lines",
        coils.lines().count()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run into a directory that holds another run's results removes the
/// files this one does not write, and says so: no trajectory of one scene
/// is left beside the coils of another.
#[test]
fn an_earlier_runs_outputs_are_removed_not_left_beside_a_new_one() {
    let dir = scratch("stale");
    let gait = dir.join("gait.toml");
    std::fs::write(&gait, steps(200, "5")).unwrap();
    let out = dir.join("out");
    let run = |scene: &str| {
        let o = hil_sim()
            .args(["run", "--scene", scene, "--gait"])
            .arg(&gait)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    run("rotate");
    for f in ["trajectory.csv", "switches.csv", "trajectory.png"] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    // Not ours: left alone.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let said = run("coil-only");
    for f in ["trajectory.csv", "switches.csv", "trajectory.png"] {
        assert!(!out.join(f).exists(), "{f} left behind");
        assert!(
            said.contains(&format!("removed {}", out.join(f).display())),
            "{said}"
        );
    }
    assert!(out.join("coils.csv").is_file());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep stopped on the way leaves the earlier sweep's table whole: the
/// new one is written beside it and renamed over it only when complete.
#[test]
fn a_sweep_stopped_on_the_way_leaves_the_earlier_table_whole() {
    let dir = scratch("sweep-stop");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let earlier = "frequency,amplitude,speed_mm_s\n1,2,3\n";
    std::fs::write(out.join("sweep.csv"), earlier).unwrap();
    let mut child = hil_sim()
        .args(["sweep", "--scene", "crawl", "--gait"])
        .arg(repo("examples/templates/crawl.toml"))
        .args([
            "--param",
            "frequency=0.5:8:40",
            "--param",
            "amplitude=2:14:40",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The partial table is opened before the grid runs.
    let partial = out.join("sweep.csv.partial");
    let mut waited = 0;
    while !partial.exists() && waited < 600 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        waited += 1;
    }
    assert!(partial.exists(), "no partial table after 30 s");
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        earlier
    );
    let _ = std::fs::remove_dir_all(&dir);
}
