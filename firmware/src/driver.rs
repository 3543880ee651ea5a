//! Output stages: what turns the current loop's voltage into a coil drive.
//!
//! [`OutputStage`] is the seam between the core and the hardware; two
//! implementations over embedded-hal 1.0 traits are here: an H-bridge
//! driven by a PWM channel and a direction pin ([`HBridge`]), and a linear
//! amplifier fed by a 16-bit SPI DAC ([`SpiDac`]). Both take the voltage
//! [`crate::Output::voltage_v`] of their axis.

use embedded_hal::digital::OutputPin;
use embedded_hal::pwm::SetDutyCycle;
use embedded_hal::spi::SpiDevice;

/// Something that applies a voltage to one coil pair.
pub trait OutputStage {
    /// The hardware's error.
    type Error;

    /// Applies `voltage_v` (signed, volt) until the next call. Values beyond
    /// the stage's range are clipped to it; a non-finite value applies zero.
    fn apply(&mut self, voltage_v: f32) -> Result<(), Self::Error>;
}

/// Why an [`HBridge`] could not apply a voltage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HBridgeError<P, D> {
    /// The PWM channel failed.
    Pwm(P),
    /// The direction pin failed.
    Direction(D),
}

/// An H-bridge: PWM duty sets |V| as a fraction of the supply, a pin sets
/// the sign (high for positive).
///
/// When the sign changes, the duty is set to zero before the direction pin
/// moves, so the bridge never drives full supply the wrong way for the
/// moment between the two writes. That needs a duty written to take effect
/// at once: a timer whose compare registers are buffered until its next
/// period (the preload of STM32 timers) must have the buffering off, as
/// the NUCLEO-F446RE board sets it. After a direction write fails, the pin's
/// level is taken as unknown: the next voltage, of either sign, zeroes the
/// duty and sets the direction again before it drives.
pub struct HBridge<P, D> {
    pwm: P,
    direction: D,
    supply_v: f32,
    /// The direction last set: `None` until the first write.
    positive: Option<bool>,
}

impl<P: SetDutyCycle, D: OutputPin> HBridge<P, D> {
    /// An H-bridge on `pwm` and `direction` with a bridge supply of
    /// `supply_v` volt (a non-positive or non-finite supply applies zero).
    pub fn new(pwm: P, direction: D, supply_v: f32) -> Self {
        HBridge {
            pwm,
            direction,
            supply_v,
            positive: None,
        }
    }

    /// Gives the PWM channel and the pin back.
    pub fn release(self) -> (P, D) {
        (self.pwm, self.direction)
    }

    /// The duty (out of `max`) for a voltage magnitude, rounded, clipped.
    fn duty(&self, magnitude_v: f32, max: u16) -> u16 {
        if !(self.supply_v.is_finite() && self.supply_v > 0.0) {
            return 0;
        }
        let frac = (magnitude_v / self.supply_v).clamp(0.0, 1.0);
        // The cast saturates; `frac` is in [0, 1].
        libm::roundf(frac * max as f32) as u16
    }
}

impl<P: SetDutyCycle, D: OutputPin> OutputStage for HBridge<P, D> {
    type Error = HBridgeError<P::Error, D::Error>;

    fn apply(&mut self, voltage_v: f32) -> Result<(), Self::Error> {
        let v = if voltage_v.is_finite() {
            voltage_v
        } else {
            0.0
        };
        let positive = v >= 0.0;
        let max = self.pwm.max_duty_cycle();
        if self.positive != Some(positive) {
            self.pwm.set_duty_cycle(0).map_err(HBridgeError::Pwm)?;
            // Unknown until the write succeeds: a failed write may have
            // moved the pin, so the next call zeroes and sets it again.
            self.positive = None;
            if positive {
                self.direction.set_high()
            } else {
                self.direction.set_low()
            }
            .map_err(HBridgeError::Direction)?;
            self.positive = Some(positive);
        }
        let duty = self.duty(v.abs(), max);
        self.pwm.set_duty_cycle(duty).map_err(HBridgeError::Pwm)
    }
}

/// A bipolar linear stage fed by a 16-bit SPI DAC in offset binary:
/// code 0 is `-full_scale_v`, 32768 zero, 65535 `+full_scale_v` (one LSB
/// short of it). Each update is one SPI transaction writing the code most
/// significant byte first, as 16-bit DACs of the AD5541/DAC8830 kind take it.
pub struct SpiDac<S> {
    spi: S,
    full_scale_v: f32,
}

impl<S: SpiDevice> SpiDac<S> {
    /// A DAC stage on `spi` whose output spans `±full_scale_v`.
    pub fn new(spi: S, full_scale_v: f32) -> Self {
        SpiDac { spi, full_scale_v }
    }

    /// Gives the SPI device back.
    pub fn release(self) -> S {
        self.spi
    }

    /// The DAC code for `voltage_v`, rounded to the nearest code.
    pub fn code(&self, voltage_v: f32) -> u16 {
        if !(voltage_v.is_finite() && self.full_scale_v.is_finite() && self.full_scale_v > 0.0) {
            return 0x8000;
        }
        let x = (voltage_v / self.full_scale_v).clamp(-1.0, 1.0);
        let code = libm::roundf(32768.0 + x * 32768.0);
        // 65536 (x = 1) saturates to 65535 in the cast.
        code as u16
    }
}

impl<S: SpiDevice> OutputStage for SpiDac<S> {
    type Error = S::Error;

    fn apply(&mut self, voltage_v: f32) -> Result<(), Self::Error> {
        let code = self.code(voltage_v);
        self.spi.write(&code.to_be_bytes())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as PinT};
    use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as PwmT};
    use embedded_hal_mock::eh1::spi::{Mock as Spi, Transaction as SpiT};
    use embedded_hal_mock::eh1::MockError;
    use std::vec;

    #[test]
    fn hbridge_sets_direction_then_duty_and_zeroes_before_reversing() {
        let pwm = Pwm::new(&[
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::set_duty_cycle(500), // +24 V of 48
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(1000), // +60 V clipped
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),   // reversing: zero first
            PwmT::set_duty_cycle(250), // -12 V
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::set_duty_cycle(0), // NaN applies zero, positive
        ]);
        let pin = Pin::new(&[
            PinT::set(State::High),
            PinT::set(State::Low),
            PinT::set(State::High),
        ]);
        let mut h = HBridge::new(pwm, pin, 48.0);
        h.apply(24.0).unwrap();
        h.apply(60.0).unwrap();
        h.apply(-12.0).unwrap();
        h.apply(f32::NAN).unwrap();
        let (mut pwm, mut pin) = h.release();
        pwm.done();
        pin.done();
    }

    #[test]
    fn hbridge_reports_pin_errors() {
        let pwm = Pwm::new(&[PwmT::max_duty_cycle(100), PwmT::set_duty_cycle(0)]);
        let pin =
            Pin::new(
                &[PinT::set(State::High).with_error(MockError::Io(std::io::ErrorKind::Other))],
            );
        let mut h = HBridge::new(pwm, pin, 48.0);
        assert!(matches!(h.apply(1.0), Err(HBridgeError::Direction(_))));
        let (mut pwm, mut pin) = h.release();
        pwm.done();
        pin.done();
    }

    #[test]
    fn hbridge_sets_the_direction_again_after_a_pin_error() {
        // A pin write that fails leaves the pin's level unknown (it may have
        // moved): the next voltage, of either sign, zeroes the duty and sets
        // the direction again before it drives.
        let pwm = Pwm::new(&[
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::set_duty_cycle(500), // +24 V of 48
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0), // reversing: zero first, then the pin fails
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::set_duty_cycle(500), // +24 V again, the pin set high first
        ]);
        let pin = Pin::new(&[
            PinT::set(State::High),
            PinT::set(State::Low).with_error(MockError::Io(std::io::ErrorKind::Other)),
            PinT::set(State::High),
        ]);
        let mut h = HBridge::new(pwm, pin, 48.0);
        h.apply(24.0).unwrap();
        assert!(matches!(h.apply(-24.0), Err(HBridgeError::Direction(_))));
        h.apply(24.0).unwrap();
        let (mut pwm, mut pin) = h.release();
        pwm.done();
        pin.done();
    }

    #[test]
    fn hbridge_rounds_the_duty_and_counts_negative_zero_as_positive() {
        let pwm = Pwm::new(&[
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::set_duty_cycle(1), // 0.024 V of 48: half a step, rounded up
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0), // 0.0239 V: under half a step
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0), // -0.0: no reversal
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(1000), // exactly the supply
        ]);
        let pin = Pin::new(&[PinT::set(State::High)]);
        let mut h = HBridge::new(pwm, pin, 48.0);
        h.apply(0.024).unwrap();
        h.apply(0.0239).unwrap();
        h.apply(-0.0).unwrap();
        h.apply(48.0).unwrap();
        let (mut pwm, mut pin) = h.release();
        pwm.done();
        pin.done();
    }

    #[test]
    fn hbridge_on_a_supply_that_is_no_positive_number_applies_zero_duty() {
        for supply in [0.0, -48.0, f32::NAN, f32::INFINITY] {
            let pwm = Pwm::new(&[
                PwmT::max_duty_cycle(1000),
                PwmT::set_duty_cycle(0),
                PwmT::set_duty_cycle(0),
            ]);
            let pin = Pin::new(&[PinT::set(State::High)]);
            let mut h = HBridge::new(pwm, pin, supply);
            h.apply(24.0).unwrap();
            let (mut pwm, mut pin) = h.release();
            pwm.done();
            pin.done();
        }
    }

    #[test]
    fn spi_dac_codes_round_to_the_nearest_and_stop_at_the_rails() {
        let d = SpiDac::new(Spi::new(&[]), 48.0);
        let lsb = 48.0 / 32768.0;
        assert_eq!(
            d.code(0.5 * lsb),
            0x8001,
            "half a step rounds away from zero"
        );
        assert_eq!(d.code(0.49 * lsb), 0x8000);
        assert_eq!(d.code(-0.0), 0x8000);
        assert_eq!(d.code(-lsb), 0x7FFF);
        assert_eq!(d.code(48.0 - lsb), 0xFFFF);
        assert_eq!(d.code(48.0), 0xFFFF, "+full scale saturates one step short");
        assert_eq!(d.code(f32::MAX), 0xFFFF);
        assert_eq!(d.code(-48.0), 0);
        assert_eq!(d.code(-f32::MAX), 0);
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(d.code(v), 0x8000, "{v}");
        }
        d.release().done();
    }

    #[test]
    fn spi_dac_without_a_positive_full_scale_stays_at_mid_scale() {
        for full_scale in [0.0, -48.0, f32::NAN, f32::INFINITY] {
            let d = SpiDac::new(Spi::new(&[]), full_scale);
            for v in [24.0, -24.0, 0.0] {
                assert_eq!(d.code(v), 0x8000, "{full_scale} {v}");
            }
            d.release().done();
        }
    }

    #[test]
    fn spi_dac_writes_offset_binary_msb_first() {
        let spi = Spi::new(&[
            SpiT::transaction_start(),
            SpiT::write_vec(vec![0x80, 0x00]),
            SpiT::transaction_end(),
            SpiT::transaction_start(),
            SpiT::write_vec(vec![0xFF, 0xFF]),
            SpiT::transaction_end(),
            SpiT::transaction_start(),
            SpiT::write_vec(vec![0x00, 0x00]),
            SpiT::transaction_end(),
            SpiT::transaction_start(),
            SpiT::write_vec(vec![0xC0, 0x00]),
            SpiT::transaction_end(),
        ]);
        let mut d = SpiDac::new(spi, 48.0);
        d.apply(0.0).unwrap();
        d.apply(100.0).unwrap();
        d.apply(-48.0).unwrap();
        d.apply(24.0).unwrap();
        d.release().done();
    }
}
