//! The simulated helmsman rig: the firmware core itself, a coil plant (R-L
//! axes and field maps) and the bistable kirigami robot of the source study,
//! behind a real pseudo-terminal, so that every test and every user can run
//! without hardware.
//!
//! A scene builds only the models it needs: a coil-only scene has no robot,
//! a centred robot uses the uniform field, crawling adds friction, swimming
//! adds drag and paddles.
//!
//! [`sim::Simulator`] binds the firmware core, the coil plant and the world
//! per control tick; [`transport`] puts it behind a pseudo-terminal or TCP.

pub mod bench;
pub mod cli;
pub mod coil;
pub mod ideal;
pub mod integrate;
pub mod output;
pub mod plot;
pub mod robot;
pub mod scene;
pub mod scenes;
pub mod sim;
pub mod sweep;
pub mod transport;
