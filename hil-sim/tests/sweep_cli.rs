//! `hil-sim sweep` as a user runs it: a small crawl grid from the shipped
//! template, and the refusals of what it cannot run.

use std::path::{Path, PathBuf};
use std::process::Command;

fn hil_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hil-sim"))
}

fn template() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/templates/crawl.toml")
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helmsman-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn a_crawl_grid_writes_one_row_per_point_and_a_picture() {
    let out = out_dir("grid");
    let run = hil_sim()
        .args(["sweep", "--scene", "crawl", "--gait"])
        .arg(template())
        .args(["--param", "frequency=1,2", "--param", "amplitude=5:10:2"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0][..4],
        ["frequency", "amplitude", "bistable", "dx_mm"]
    );
    assert_eq!(rows.len(), 5, "{csv}");
    let speed = rows[0].iter().position(|c| *c == "speed_mm_s").unwrap();
    let at = |f: &str, a: &str| -> f64 {
        rows.iter()
            .find(|r| r[0] == f && r[1] == a)
            .unwrap_or_else(|| panic!("no row {f}, {a} in {csv}"))[speed]
            .parse()
            .unwrap()
    };
    // The quarter-period gait crawls toward +Y at every point, faster at
    // the higher frequency (a stroke per period) and at the larger field
    // (a wider opening).
    for (f, a) in [("1", "5"), ("1", "10"), ("2", "5"), ("2", "10")] {
        assert!(at(f, a) > 0.0, "{f} Hz {a} mT: {}", at(f, a));
    }
    assert!(at("2", "10") > 1.5 * at("1", "10"), "{csv}");
    assert!(at("2", "10") > 2.0 * at("2", "5"), "{csv}");
    let png = std::fs::read(out.join("sweep.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn what_a_sweep_cannot_run_is_refused_before_anything_runs() {
    let cases: [(&[&str], &str); 5] = [
        (&["--param", "frequency"], "want NAME=V1,V2"),
        (
            &["--param", "frequency=1,x"],
            "\"x\" is not a finite number",
        ),
        (
            &["--param", "frequency=1", "--param", "speed=1"],
            "parameter speed appears in neither",
        ),
        (&["--param", "frequency=1"], "placeholder {amplitude}"),
        (
            &["--param", "frequency=1", "--param", "amplitude=40"],
            "at frequency=1, amplitude=40",
        ),
    ];
    for (params, want) in cases {
        let out = out_dir("refused");
        let run = hil_sim()
            .args(["sweep", "--scene", "crawl", "--gait"])
            .arg(template())
            .args(params)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{params:?} ran");
        assert!(stderr.contains(want), "{params:?}: {stderr}");
        assert!(!out.exists(), "{params:?} wrote {}", out.display());
    }
}

#[test]
fn a_point_whose_scene_is_invalid_is_refused_before_anything_runs() {
    let dir = out_dir("unit-template");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("unit.toml");
    std::fs::write(
        &scene,
        "name = \"u\"\nmodels = [\"robot\"]\n[[robot]]\nunit = { lc_mm = {lc}, lt_mm = {lt} }\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = hil_sim()
        .arg("sweep")
        .arg("--scene")
        .arg(&scene)
        .args(["--param", "lc=0.1:0.7:3", "--param", "lt=0.5,-1"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("at lc=0.1, lt=-1: ")
            && stderr.contains("unit.lt_mm must be positive, got -1"),
        "{stderr}"
    );
    assert!(!out.exists(), "wrote {}", out.display());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sweep_whose_every_point_fails_exits_with_an_error_and_keeps_its_rows() {
    let dir = out_dir("all-fail");
    std::fs::create_dir_all(&dir).unwrap();
    // More segments than the device stores: each point is refused at its
    // upload, a result of the run.
    let mut gait = String::from("name = \"long\"\n");
    for _ in 0..1025 {
        gait.push_str("[[step]]\nduration = \"1 ms\"\ny = \"{a} mT\"\n");
    }
    let path = dir.join("long.toml");
    std::fs::write(&path, gait).unwrap();
    let out = dir.join("out");
    let run = hil_sim()
        .args(["sweep", "--scene", "crawl", "--gait"])
        .arg(&path)
        .args(["--param", "a=1,2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("every point ended in a fault or an error"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(
        csv.contains("the device stores at most 1024 segments"),
        "{csv}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_point_limit_applies_to_the_part_a_shard_runs() {
    let run_shard = |shard: &str, out: &Path| {
        hil_sim()
            .args(["sweep", "--scene", "crawl", "--gait"])
            .arg(template())
            .args([
                "--param",
                "frequency=1:10:400",
                "--param",
                "amplitude=1:10:400",
                "--shard",
                shard,
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap()
    };
    // 160 000 points in 40 000 parts: this part has four.
    let out = out_dir("shard");
    let run = run_shard("1/40000", &out);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(out.join("sweep.png").is_file());
    assert!(!out.join("sweep.csv.partial").exists());
    // More parts than points: the last part holds none, and says so; the
    // picture of the earlier part in the same directory is removed.
    let run = run_shard("160001/160002", &out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stdout.contains("shard 160001/160002 holds none of the grid's 160000 points"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1, "{csv}");
    assert!(csv.starts_with("frequency,amplitude,"), "{csv}");
    assert!(!out.join("sweep.png").exists());
    assert!(stdout.contains("removed "), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
    let whole = out_dir("whole");
    let run = run_shard("1/1", &whole);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("the grid has 160000 points"), "{stderr}");
    assert!(!whole.exists());
}

/// The fields of one CSV line: a quoted field may hold commas and doubled
/// quotes.
fn fields(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let (mut quoted, mut chars) = (false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().unwrap().push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(String::new()),
            (c, _) => out.last_mut().unwrap().push(c),
        }
    }
    out
}

#[test]
fn a_device_fault_is_a_sentence_in_the_failure_column() {
    let dir = out_dir("fault");
    std::fs::create_dir_all(&dir).unwrap();
    // Every axis near its limit for ten minutes: the coils' thermal model
    // trips, the x axis first at its 30 mT.
    let gait = dir.join("hot.toml");
    std::fs::write(
        &gait,
        "name = \"hot\"\n[[step]]\nduration = \"600 s\"\nx = \"{a} mT\"\ny = \"25 mT\"\nz = \"15 mT\"\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = hil_sim()
        .args(["sweep", "--scene", "coil-only", "--gait"])
        .arg(&gait)
        .args(["--param", "a=30", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<String>> = csv.lines().map(fields).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    let column = rows[0].iter().position(|c| c == "failure").unwrap();
    assert_eq!(rows[1].len(), rows[0].len(), "{csv}");
    let failure = &rows[1][column];
    assert!(
        failure.starts_with("coil over temperature on x at ") && failure.ends_with(" s"),
        "{csv}"
    );
    let at: f64 = failure["coil over temperature on x at ".len()..failure.len() - 2]
        .parse()
        .unwrap_or_else(|e| panic!("{failure}: {e}"));
    assert!(at > 0.0 && at < 600.0, "{failure}");
    let _ = std::fs::remove_dir_all(&dir);
}
