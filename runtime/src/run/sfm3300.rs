//! Driver for the Sensirion SFM3300 flow sensor, generic over the
//! embedded-hal 1.0 [`I2c`] trait (so it runs on `linux-embedded-hal`'s
//! `I2cdev` and is tested against `embedded-hal-mock`).
//!
//! Protocol (datasheet): 7-bit address 0x40; the command 0x1000 starts
//! continuous flow measurement; every read returns 3 bytes — the 16-bit
//! value MSB first and a CRC-8 (polynomial 0x31, initial value 0x00) over
//! those two bytes. flow (slm) = (raw − 32768) / 120. The first reading
//! after the start command is not valid and is discarded.
//!
//! A frame with a wrong CRC is an error, never a value.

use embedded_hal::i2c::{Error as I2cError, ErrorKind as I2cErrorKind, I2c};

/// Default I2C address.
pub const ADDRESS: u8 = 0x40;
/// Start continuous measurement.
pub const START_MEASUREMENT: [u8; 2] = [0x10, 0x00];
/// Raw offset of zero flow.
pub const OFFSET: f64 = 32768.0;
/// Raw counts per slm.
pub const SCALE_PER_SLM: f64 = 120.0;

/// CRC-8 of the SFM3300: polynomial 0x31 (x⁸ + x⁵ + x⁴ + 1), initial value
/// 0x00, no reflection, no final XOR.
pub fn crc8(data: &[u8]) -> u8 {
    let mut crc = 0u8;
    for &b in data {
        crc ^= b;
        for _ in 0..8 {
            crc = if crc & 0x80 != 0 { (crc << 1) ^ 0x31 } else { crc << 1 };
        }
    }
    crc
}

/// A driver error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The bus transaction failed.
    I2c(E),
    /// The CRC of a frame did not match.
    Crc { expected: u8, received: u8 },
    /// `read_flow` before `start`.
    NotStarted,
}

impl<E: I2cError> Error<E> {
    /// The bus error kind, if it is a bus error.
    pub fn i2c_kind(&self) -> Option<I2cErrorKind> {
        match self {
            Error::I2c(e) => Some(e.kind()),
            _ => None,
        }
    }
}

/// The SFM3300 on a bus.
pub struct Sfm3300<I> {
    i2c: I,
    address: u8,
    started: bool,
    discard_next: bool,
}

impl<I: I2c> Sfm3300<I> {
    /// A sensor at the default address.
    pub fn new(i2c: I) -> Self {
        Self::with_address(i2c, ADDRESS)
    }
    pub fn with_address(i2c: I, address: u8) -> Self {
        Self { i2c, address, started: false, discard_next: false }
    }
    /// Send the start command; the next frame will be discarded.
    pub fn start(&mut self) -> Result<(), Error<I::Error>> {
        self.i2c.write(self.address, &START_MEASUREMENT).map_err(Error::I2c)?;
        self.started = true;
        self.discard_next = true;
        Ok(())
    }
    /// One raw frame, CRC-checked.
    pub fn read_raw(&mut self) -> Result<u16, Error<I::Error>> {
        let mut b = [0u8; 3];
        self.i2c.read(self.address, &mut b).map_err(Error::I2c)?;
        let expected = crc8(&b[..2]);
        if expected != b[2] {
            return Err(Error::Crc { expected, received: b[2] });
        }
        Ok(u16::from_be_bytes([b[0], b[1]]))
    }
    /// The flow in standard litres per minute (positive = the sensor's
    /// arrow direction).
    pub fn read_flow_slm(&mut self) -> Result<f64, Error<I::Error>> {
        if !self.started {
            return Err(Error::NotStarted);
        }
        if self.discard_next {
            self.read_raw()?;
            self.discard_next = false;
        }
        let raw = self.read_raw()?;
        Ok((raw as f64 - OFFSET) / SCALE_PER_SLM)
    }
    /// Give the bus back.
    pub fn release(self) -> I {
        self.i2c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction};

    fn frame(raw: u16) -> Vec<u8> {
        let b = raw.to_be_bytes();
        vec![b[0], b[1], crc8(&b)]
    }

    #[test]
    fn crc8_known_values() {
        // Hand-computed with polynomial 0x31, init 0x00.
        assert_eq!(crc8(&[]), 0x00);
        assert_eq!(crc8(&[0x01]), 0x31);
        assert_eq!(crc8(&[0x80, 0x00]), 0x23);
    }

    #[test]
    fn good_frame_after_discarded_first_frame() {
        let expect = [
            Transaction::write(ADDRESS, START_MEASUREMENT.to_vec()),
            Transaction::read(ADDRESS, frame(0xFFFF)), // first frame: discarded
            Transaction::read(ADDRESS, frame(32768 + 1200)),
            Transaction::read(ADDRESS, frame(32768 - 600)),
        ];
        let mut s = Sfm3300::new(Mock::new(&expect));
        assert_eq!(s.read_flow_slm(), Err(Error::NotStarted));
        s.start().unwrap();
        assert_eq!(s.read_flow_slm().unwrap(), 10.0);
        assert_eq!(s.read_flow_slm().unwrap(), -5.0);
        s.release().done();
    }

    #[test]
    fn scale_and_offset() {
        let expect = [
            Transaction::write(ADDRESS, START_MEASUREMENT.to_vec()),
            Transaction::read(ADDRESS, frame(32768)),
            Transaction::read(ADDRESS, frame(32768)),
            Transaction::read(ADDRESS, frame(32768 + 30000)),
            Transaction::read(ADDRESS, frame(0)),
        ];
        let mut s = Sfm3300::new(Mock::new(&expect));
        s.start().unwrap();
        assert_eq!(s.read_flow_slm().unwrap(), 0.0);
        assert_eq!(s.read_flow_slm().unwrap(), 250.0);
        assert!((s.read_flow_slm().unwrap() - (-32768.0 / 120.0)).abs() < 1e-12);
        s.release().done();
    }

    #[test]
    fn bad_crc_is_an_error_not_a_value() {
        let mut bad = frame(32768 + 120);
        bad[2] ^= 0x01;
        let expect = [
            Transaction::write(ADDRESS, START_MEASUREMENT.to_vec()),
            Transaction::read(ADDRESS, frame(1)),
            Transaction::read(ADDRESS, bad.clone()),
        ];
        let mut s = Sfm3300::new(Mock::new(&expect));
        s.start().unwrap();
        match s.read_flow_slm() {
            Err(Error::Crc { received, .. }) => assert_eq!(received, bad[2]),
            other => panic!("expected a CRC error, got {other:?}"),
        }
        s.release().done();
    }

    #[test]
    fn bus_error_reports_its_kind() {
        let expect = [Transaction::write(ADDRESS, START_MEASUREMENT.to_vec()).with_error(I2cErrorKind::Bus)];
        let mut s = Sfm3300::new(Mock::new(&expect));
        let e = s.start().unwrap_err();
        assert_eq!(e.i2c_kind(), Some(I2cErrorKind::Bus));
        s.release().done();
    }
}
