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
