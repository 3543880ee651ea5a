//! The virtual coils: one first-order R-L model per axis, driven by the
//! current loop's voltage, standing in for the H-bridges and coil pairs a
//! real board has. Their currents are what the core "measures", so the
//! current loop, the tracking check and telemetry run as on a board.

use helmsman_firmware::CoilParams;

/// Three R-L coil pairs.
pub struct Coils {
    current_a: [f32; 3],
    /// Per-tick decay `exp(-R dt / L)`.
    decay: [f32; 3],
    /// Per-tick gain from volts to amperes, `(1 - decay) / R`.
    gain: [f32; 3],
    v_max: [f32; 3],
}

impl Coils {
    /// Coils of `params` stepped every `dt_s` seconds.
    pub fn new(params: &[CoilParams; 3], dt_s: f32) -> Self {
        let mut coils = Coils {
            current_a: [0.0; 3],
            decay: [0.0; 3],
            gain: [0.0; 3],
            v_max: [0.0; 3],
        };
        for (i, p) in params.iter().enumerate() {
            // The exact zero-order-hold step of L di/dt = V - R i: stable
            // for any dt, unlike a forward Euler step.
            let decay = libm::expf(-p.r_ohm * dt_s / p.l_h);
            coils.decay[i] = decay;
            coils.gain[i] = (1.0 - decay) / p.r_ohm;
            coils.v_max[i] = p.v_max;
        }
        coils
    }

    /// The coil currents now, A.
    pub fn current_a(&self) -> [f32; 3] {
        self.current_a
    }

    /// Applies `voltage_v` for one tick, clipped to the driver's supply as
    /// an H-bridge would, if `enabled` (the drivers' enable line is high).
    /// With the line low the bridges conduct nothing of their own: the
    /// coil current freewheels through their diodes into the supply, which
    /// drives it towards zero with the full supply voltage, and stops
    /// there.
    pub fn step(&mut self, voltage_v: [f32; 3], enabled: bool) {
        for (i, command) in voltage_v.into_iter().enumerate() {
            let now = self.current_a[i];
            let v = if !enabled {
                -self.v_max[i] * now.signum()
            } else if command.is_finite() {
                command.clamp(-self.v_max[i], self.v_max[i])
            } else {
                0.0
            };
            let next = now * self.decay[i] + v * self.gain[i];
            // The diodes block once the current has reached zero.
            self.current_a[i] = if !enabled && next * now <= 0.0 {
                0.0
            } else {
                next
            };
        }
    }
}
