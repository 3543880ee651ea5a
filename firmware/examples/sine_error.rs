//! Worst-case error of each sine method against `f64`, for the table in
//! `docs/benchmarks/sine.md`. Run with
//! `cargo run --release -p helmsman-firmware --example sine_error`.

use helmsman_firmware::sine::{worst_error, Method, ERROR_BUDGET};

fn main() {
    // 2^26 phases, every 64th step of the u32 phase: the table's
    // interpolation midpoints and the polynomials' extrema are all sampled
    // within 2^-26 of a turn.
    let samples = 1 << 26;
    let exact = |p: u32| (std::f64::consts::TAU * p as f64 / 4_294_967_296.0).sin();
    println!("| method | worst abs error | x budget (7.6e-6) |");
    println!("|---|---|---|");
    for m in Method::ALL {
        let e = worst_error(m, samples, exact);
        println!(
            "| {} | {:.2e} | {:.3} |",
            m.name(),
            e,
            e / ERROR_BUDGET as f64
        );
    }
}
