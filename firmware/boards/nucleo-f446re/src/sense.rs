//! Coil current sensing: ADC1 on PA0, PA1, PA4 (Arduino A0, A1, A2), one
//! current-sense amplifier per axis.
//!
//! Each axis has a shunt of [`SHUNT_OHM`] in series with the coil and a
//! bidirectional amplifier of gain [`AMP_GAIN`] whose output sits at
//! [`ZERO_V`] for zero current (an INA240A1 with REF1/REF2 splitting 3.3 V
//! does exactly this, and rejects the PWM's common-mode swing), so
//! ±16.5 A span the ADC's 0..3.3 V: the reference coil's 15 A at 30 mT
//! with a little headroom.

use helmsman_firmware::CurrentSense;
use stm32f4xx_hal::adc::config::{AdcConfig, Clock, SampleTime};
use stm32f4xx_hal::adc::Adc;
use stm32f4xx_hal::gpio::{Analog, PA0, PA1, PA4};
use stm32f4xx_hal::pac::ADC1;
use stm32f4xx_hal::rcc::Rcc;

/// Shunt resistance, ohm.
pub const SHUNT_OHM: f32 = 0.005;
/// Amplifier gain, V/V.
pub const AMP_GAIN: f32 = 20.0;
/// Amplifier output at zero current, V (half the 3.3 V reference).
pub const ZERO_V: f32 = 1.65;
/// The largest current the sensing reports, either way, A: the amplifier's
/// swing from [`ZERO_V`] to either rail of the ADC, 16.5 A. Beyond it the
/// reading saturates, so the core keeps its overcurrent trip below it.
pub const RANGE_A: f32 = ZERO_V / (AMP_GAIN * SHUNT_OHM);
/// ADC reference (VDDA on the Nucleo), V.
const VREF_V: f32 = 3.3;
/// Full scale of the 12-bit ADC.
const FULL_SCALE: f32 = 4095.0;

/// The three sense channels.
pub struct Sense {
    adc: Adc<ADC1>,
    pins: (PA0<Analog>, PA1<Analog>, PA4<Analog>),
}

impl Sense {
    /// ADC1 on the three sense pins.
    pub fn new(adc1: ADC1, pins: (PA0<Analog>, PA1<Analog>, PA4<Analog>), rcc: &mut Rcc) -> Self {
        // PCLK2 runs at 90 MHz; the ADC allows at most 36 MHz, so divide
        // by 4 (22.5 MHz). The default, by 2, would overclock it.
        let config = AdcConfig::default().clock(Clock::Pclk2_div_4);
        Sense {
            adc: Adc::new(adc1, true, config, rcc),
            pins,
        }
    }

    fn amps(code: u16) -> f32 {
        let volts = f32::from(code) * (VREF_V / FULL_SCALE);
        (volts - ZERO_V) / (AMP_GAIN * SHUNT_OHM)
    }
}

impl CurrentSense for Sense {
    type Error = core::convert::Infallible;

    fn read(&mut self) -> Result<[f32; 3], Self::Error> {
        // 56 cycles at the 22.5 MHz ADC clock: 3.1 µs per channel, about
        // 10 µs for all three, a tenth of a tick.
        let t = SampleTime::Cycles_56;
        let x = self.adc.convert(&self.pins.0, t);
        let y = self.adc.convert(&self.pins.1, t);
        let z = self.adc.convert(&self.pins.2, t);
        Ok([Self::amps(x), Self::amps(y), Self::amps(z)])
    }
}
