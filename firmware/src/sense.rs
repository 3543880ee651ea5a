//! Current sensing: where the measured coil currents come from.
//!
//! [`CurrentSense`] is the seam; [`SpiAdc`] implements it for a
//! three-channel simultaneous-sampling ADC read over SPI. A board without
//! sensing passes the current setpoints to [`crate::Device::tick`] and sets
//! `Config::current_sense` to `false`.

use embedded_hal::spi::SpiDevice;

/// Something that measures the three coil currents.
pub trait CurrentSense {
    /// The hardware's error.
    type Error;

    /// The currents of x, y and z in A.
    fn read(&mut self) -> Result<[f32; 3], Self::Error>;
}

/// A three-channel ADC whose conversion result is read as one SPI
/// transaction of six bytes: x, y and z as big-endian two's-complement
/// 16-bit samples. Each channel has its own scale (A per LSB, from the shunt
/// and amplifier gain) and offset (A).
pub struct SpiAdc<S> {
    spi: S,
    amps_per_lsb: [f32; 3],
    offset_a: [f32; 3],
}

impl<S: SpiDevice> SpiAdc<S> {
    /// An ADC on `spi` with per-channel scale and offset.
    pub fn new(spi: S, amps_per_lsb: [f32; 3], offset_a: [f32; 3]) -> Self {
        SpiAdc {
            spi,
            amps_per_lsb,
            offset_a,
        }
    }

    /// Gives the SPI device back.
    pub fn release(self) -> S {
        self.spi
    }
}

impl<S: SpiDevice> CurrentSense for SpiAdc<S> {
    type Error = S::Error;

    fn read(&mut self) -> Result<[f32; 3], Self::Error> {
        let mut raw = [0u8; 6];
        self.spi.read(&mut raw)?;
        let [x0, x1, y0, y1, z0, z1] = raw;
        let codes = [[x0, x1], [y0, y1], [z0, z1]].map(i16::from_be_bytes);
        let mut out = [0f32; 3];
        for ((o, code), (k, offset)) in out
            .iter_mut()
            .zip(codes)
            .zip(self.amps_per_lsb.iter().zip(&self.offset_a))
        {
            *o = code as f32 * k + offset;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal_mock::eh1::spi::{Mock as Spi, Transaction as SpiT};
    use std::vec;

    #[test]
    fn reads_three_signed_channels_with_scale_and_offset() {
        let spi = Spi::new(&[
            SpiT::transaction_start(),
            // 1000, -2000, 32767
            SpiT::read_vec(vec![0x03, 0xE8, 0xF8, 0x30, 0x7F, 0xFF]),
            SpiT::transaction_end(),
        ]);
        let mut adc = SpiAdc::new(spi, [0.001, 0.001, 0.0005], [0.0, 0.1, 0.0]);
        let i = adc.read().unwrap();
        assert!((i[0] - 1.0).abs() < 1e-6);
        assert!((i[1] - (-1.9)).abs() < 1e-6);
        assert!((i[2] - 16.3835).abs() < 1e-4);
        adc.release().done();
    }
}
