//! What the world reports at an instant, and its CSV form.

use serde::Serialize;

/// One module at an instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleSample {
    /// The module's label.
    pub label: String,
    /// Global x of the centre (m).
    pub x_m: f64,
    /// Global y of the centre (m).
    pub y_m: f64,
    /// Heading psi (rad, unwrapped).
    pub psi_rad: f64,
    /// Tilt angle θa (rad).
    pub theta_a_rad: f64,
    /// Stable state: 0 for State \[0\], 1 for State \[1\].
    pub state: u8,
    /// The unit's extension 2 Lx sin θa (m).
    pub extension_m: f64,
    /// Whether the module is in the water.
    pub in_water: bool,
    /// Field at the module in its body frame (T).
    pub b_body_t: [f64; 3],
    /// Field at the module in the global frame (T).
    pub b_t: [f64; 3],
}

/// The world at an instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Simulated time (s).
    pub t_s: f64,
    /// Global field at the first module (or the workspace centre) (T).
    pub b_t: [f64; 3],
    /// Every module.
    pub modules: Vec<ModuleSample>,
    /// Width of the channel (m), if there is a wall.
    pub wall_width_m: Option<f64>,
    /// Global position of the cylinder's rear face (m), if there is one.
    pub cylinder_m: Option<[f64; 2]>,
}

impl Sample {
    /// The CSV header for samples of a world with `modules` modules.
    pub fn csv_header(modules: usize) -> String {
        let mut h = String::from("t_s,bx_mt,by_mt,bz_mt");
        for i in 0..modules {
            for c in [
                "x_mm",
                "y_mm",
                "psi_deg",
                "theta_deg",
                "state",
                "ext_mm",
                "water",
            ] {
                h.push_str(&format!(",m{i}_{c}"));
            }
        }
        h.push_str(",wall_mm,cyl_x_mm,cyl_y_mm");
        h
    }

    /// This sample as one CSV row matching [`Sample::csv_header`] (study
    /// units: mm, mT, degrees); absent values are empty.
    pub fn csv_row(&self) -> String {
        let mut r = format!(
            "{},{},{},{}",
            self.t_s,
            self.b_t[0] * 1e3,
            self.b_t[1] * 1e3,
            self.b_t[2] * 1e3
        );
        for m in &self.modules {
            r.push_str(&format!(
                ",{},{},{},{},{},{},{}",
                m.x_m * 1e3,
                m.y_m * 1e3,
                m.psi_rad.to_degrees(),
                m.theta_a_rad.to_degrees(),
                m.state,
                m.extension_m * 1e3,
                u8::from(m.in_water)
            ));
        }
        let opt = |v: Option<f64>| v.map(|v| (v * 1e3).to_string()).unwrap_or_default();
        r.push_str(&format!(
            ",{},{},{}",
            opt(self.wall_width_m),
            opt(self.cylinder_m.map(|c| c[0])),
            opt(self.cylinder_m.map(|c| c[1]))
        ));
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_has_as_many_columns_as_the_header() {
        let m = ModuleSample {
            label: "ys".into(),
            x_m: 0.001,
            y_m: 0.0,
            psi_rad: 0.0,
            theta_a_rad: 0.1,
            state: 0,
            extension_m: 0.0,
            in_water: false,
            b_body_t: [0.0; 3],
            b_t: [0.0, 0.01, 0.0],
        };
        let s = Sample {
            t_s: 0.5,
            b_t: [0.0, 0.01, 0.0],
            modules: vec![m.clone(), m],
            wall_width_m: None,
            cylinder_m: Some([0.0, 0.02]),
        };
        let cols = |l: &str| l.split(',').count();
        assert_eq!(cols(&Sample::csv_header(2)), cols(&s.csv_row()));
        assert!(s.csv_row().starts_with("0.5,0,10,0,1,0,0,"));
    }
}
