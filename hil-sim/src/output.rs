//! What a simulated run leaves behind: CSV files and plots.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::robot::world::Sample;
use crate::sim::Record;

/// Writes `coils.csv` (per sample: tick, state, setpoints, currents and the
/// centre field) and, when the scene has a world, `trajectory.csv` and (with
/// a robot) `trajectory.png` into `dir`; returns the paths written.
pub fn write(dir: &Path, records: &[Record], tick_hz: u32) -> anyhow::Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();

    let mut coils = String::from(
        "t_s,tick,state,sp_x_mt,sp_y_mt,sp_z_mt,i_x_a,i_y_a,i_z_a,bx_mt,by_mt,bz_mt\n",
    );
    let tick_s = 1.0 / f64::from(tick_hz.max(1));
    for r in records {
        let _ = writeln!(
            coils,
            "{},{},{:?},{},{},{},{},{},{},{},{},{}",
            r.tick as f64 * tick_s,
            r.tick,
            r.state,
            r.setpoint_mt[0],
            r.setpoint_mt[1],
            r.setpoint_mt[2],
            r.current_a[0],
            r.current_a[1],
            r.current_a[2],
            r.field_mt[0],
            r.field_mt[1],
            r.field_mt[2],
        );
    }
    let path = dir.join("coils.csv");
    fs::write(&path, coils).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);

    let samples: Vec<Sample> = records.iter().filter_map(|r| r.world.clone()).collect();
    if let Some(first) = samples.first() {
        let mut csv = Sample::csv_header(first.modules.len());
        csv.push('\n');
        for s in &samples {
            csv.push_str(&s.csv_row());
            csv.push('\n');
        }
        let path = dir.join("trajectory.csv");
        fs::write(&path, csv).with_context(|| format!("cannot write {}", path.display()))?;
        written.push(path);
        if !first.modules.is_empty() {
            let path = dir.join("trajectory.png");
            crate::plot::trajectory_png(&path, &samples)
                .with_context(|| format!("cannot draw {}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}
