//! The `linux` backend: the test lung on Linux devices.
//!
//! - Actuator: a sysfs PWM channel (`<pwm_chip>/pwm<N>/{period,duty_cycle,enable}`)
//!   driving an H-bridge, plus a direction line (a sysfs GPIO `value` file:
//!   1 = positive duty, plate up) and an optional H-bridge enable line.
//! - Pressures p_aw, p_bel and the plate height h: IIO ADC channels,
//!   `in_voltageN_raw` × scale (`in_voltageN_scale` or the shared
//!   `in_voltage_scale`, mV per count by the IIO ABI), then per-channel
//!   calibration `value = gain · mV + offset` in hPa (pressures) or mm (h).
//! - Flow: the SFM3300 on I2C ([`super::sfm3300`]) via `linux-embedded-hal`,
//!   slm → L/s, then calibration `value = gain · L/s + offset`.
//!
//! All paths come from `[runtime.linux]`, so tests point them at a
//! temporary directory. Files are opened in `configure`; per cycle the
//! backend only `pread`s and `pwrite`s already-open descriptors into stack
//! buffers (no allocation). The duty and enable descriptors are registered
//! with the supervisor's second-signal handler, which zeroes them.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::FileExt;
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

use embedded_hal::i2c::I2c;
use serde::Deserialize;
use testlung::units;

use super::backend::{Backend, BackendError, ErrorKind, PwmCommand, Reading, Sensors};
use super::sfm3300::Sfm3300;

/// Calibration of one channel: `value = gain · input + offset`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Calibration {
    pub gain: f64,
    pub offset: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Self { gain: 1.0, offset: 0.0 }
    }
}

impl Calibration {
    #[inline]
    pub fn apply(&self, x: f64) -> f64 {
        self.gain * x + self.offset
    }
}

/// Per-channel calibrations.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Calibrations {
    /// hPa per mV, hPa.
    pub p_aw: Calibration,
    /// hPa per mV, hPa.
    pub p_bel: Calibration,
    /// mm per mV, mm.
    pub h: Calibration,
    /// (L/s) per (L/s), L/s.
    pub flow: Calibration,
}

/// `[runtime.linux]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinuxConfig {
    /// PWM chip directory, e.g. /sys/class/pwm/pwmchip0.
    pub pwm_chip: PathBuf,
    /// PWM channel on the chip (exported if `pwm<N>` does not exist).
    pub pwm_channel: u32,
    /// PWM period, ns (default 50 000 = 20 kHz).
    pub pwm_period_ns: u64,
    /// Direction line: a sysfs GPIO `value` file (1 = positive duty).
    pub direction_gpio: PathBuf,
    /// Optional H-bridge enable line (sysfs GPIO `value` file).
    pub enable_gpio: Option<PathBuf>,
    /// IIO device directory, e.g. /sys/bus/iio/devices/iio:device0.
    pub iio_device: PathBuf,
    pub p_aw_channel: u32,
    pub p_bel_channel: u32,
    pub h_channel: u32,
    /// I2C bus device of the SFM3300.
    pub i2c_bus: PathBuf,
    pub sfm3300_address: u8,
    pub calibration: Calibrations,
}

impl Default for LinuxConfig {
    fn default() -> Self {
        Self {
            pwm_chip: "/sys/class/pwm/pwmchip0".into(),
            pwm_channel: 0,
            pwm_period_ns: 50_000,
            direction_gpio: "/sys/class/gpio/gpio17/value".into(),
            enable_gpio: None,
            iio_device: "/sys/bus/iio/devices/iio:device0".into(),
            p_aw_channel: 0,
            p_bel_channel: 1,
            h_channel: 2,
            i2c_bus: "/dev/i2c-1".into(),
            sfm3300_address: super::sfm3300::ADDRESS,
            calibration: Calibrations::default(),
        }
    }
}

impl LinuxConfig {
    /// Resolve relative paths against `dir` (the config file's directory).
    pub fn resolve_relative(&mut self, dir: &Path) {
        for p in [&mut self.pwm_chip, &mut self.direction_gpio, &mut self.iio_device, &mut self.i2c_bus] {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
        if let Some(p) = &mut self.enable_gpio {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
    }
}

/// A flow sensor the Linux backend can read (the SFM3300 on any bus).
pub trait FlowSensor {
    fn start(&mut self) -> Result<(), BackendError>;
    /// Flow in L/s.
    fn read_lps(&mut self) -> Result<f64, BackendError>;
}

impl<I: I2c> FlowSensor for Sfm3300<I> {
    fn start(&mut self) -> Result<(), BackendError> {
        Sfm3300::start(self).map_err(|_| BackendError::new(ErrorKind::Io, "SFM3300: start command failed on the I2C bus"))
    }
    #[inline]
    fn read_lps(&mut self) -> Result<f64, BackendError> {
        match self.read_flow_slm() {
            Ok(slm) => Ok(slm / 60.0),
            Err(super::sfm3300::Error::Crc { .. }) => Err(BackendError::new(ErrorKind::Protocol, "SFM3300: CRC mismatch")),
            Err(super::sfm3300::Error::NotStarted) => Err(BackendError::new(ErrorKind::State, "SFM3300: not started")),
            Err(super::sfm3300::Error::I2c(_)) => Err(BackendError::new(ErrorKind::Io, "SFM3300: I2C read failed")),
        }
    }
}

/// Opens the flow sensor in `configure` (so the I2C device is touched only then).
pub type FlowFactory = Box<dyn FnMut(&LinuxConfig) -> Result<Box<dyn FlowSensor + Send>, BackendError> + Send>;

fn sfm3300_on_i2cdev(cfg: &LinuxConfig) -> Result<Box<dyn FlowSensor + Send>, BackendError> {
    let dev = linux_embedded_hal::I2cdev::new(&cfg.i2c_bus)
        .map_err(|e| BackendError::owned(ErrorKind::Config, format!("runtime.linux.i2c_bus {}: {e}", cfg.i2c_bus.display())))?;
    Ok(Box::new(Sfm3300::with_address(dev, cfg.sfm3300_address)))
}

struct Adc {
    file: File,
    scale_mv: f64,
    cal: Calibration,
}

struct Open {
    duty: File,
    enable: File,
    direction: File,
    enable_line: Option<File>,
    adc: [Adc; 3],
    flow: Box<dyn FlowSensor + Send>,
    last_dir: Option<bool>,
    last_enable: Option<bool>,
}

/// The Linux devices backend.
pub struct LinuxBackend {
    cfg: LinuxConfig,
    factory: FlowFactory,
    dev: Option<Open>,
}

const NOT_CONFIGURED: BackendError = BackendError::new(ErrorKind::State, "linux backend used before configure");

fn open_rw(p: &Path, what: &str) -> Result<File, BackendError> {
    OpenOptions::new()
        .read(true)
        .write(true)
        .open(p)
        .map_err(|e| BackendError::owned(ErrorKind::Config, format!("{what} {}: {e}", p.display())))
}

fn write_text(p: &Path, text: &str, what: &str) -> Result<(), BackendError> {
    std::fs::write(p, text).map_err(|e| BackendError::owned(ErrorKind::Config, format!("writing {what} {}: {e}", p.display())))
}

fn read_scale(dir: &Path, ch: u32) -> Result<f64, BackendError> {
    let own = dir.join(format!("in_voltage{ch}_scale"));
    let shared = dir.join("in_voltage_scale");
    let p = if own.exists() { own } else { shared };
    let s = std::fs::read_to_string(&p).map_err(|e| BackendError::owned(ErrorKind::Config, format!("IIO scale {}: {e}", p.display())))?;
    let v: f64 = s.trim().parse().map_err(|_| BackendError::owned(ErrorKind::Config, format!("IIO scale {} is not a number: {:?}", p.display(), s.trim())))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(BackendError::owned(ErrorKind::Config, format!("IIO scale {} must be positive, is {v}", p.display())));
    }
    Ok(v)
}

/// Write `text` at offset 0 of an open sysfs attribute (truncating a
/// regular file first, which sysfs ignores). Allocation-free.
#[inline]
fn put(f: &File, text: &[u8], what: &'static str) -> Result<(), BackendError> {
    // SAFETY: ftruncate on a valid descriptor; its failure is irrelevant.
    unsafe { libc::ftruncate(f.as_raw_fd(), 0) };
    f.write_at(text, 0).map(|_| ()).map_err(|e| BackendError::io(what, &e))
}

/// Decimal text of `v` into `buf`, followed by a newline; returns the slice.
#[inline]
fn decimal(v: u64, buf: &mut [u8; 24]) -> &[u8] {
    let mut i = buf.len();
    i -= 1;
    buf[i] = b'\n';
    let mut x = v;
    loop {
        i -= 1;
        buf[i] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    &buf[i..]
}

/// Parse a (possibly signed) decimal integer followed by whitespace.
#[inline]
fn parse_int(b: &[u8]) -> Option<i64> {
    let mut i = 0;
    while i < b.len() && b[i].is_ascii_whitespace() {
        i += 1;
    }
    let neg = i < b.len() && b[i] == b'-';
    if neg {
        i += 1;
    }
    let start = i;
    let mut v: i64 = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        v = v.checked_mul(10)?.checked_add((b[i] - b'0') as i64)?;
        i += 1;
    }
    if i == start || b[i..].iter().any(|c| !c.is_ascii_whitespace()) {
        return None;
    }
    Some(if neg { -v } else { v })
}

impl LinuxBackend {
    /// With the SFM3300 on the configured I2C bus.
    pub fn new(cfg: LinuxConfig) -> Self {
        Self::with_flow_sensor(cfg, Box::new(sfm3300_on_i2cdev))
    }
    /// With another flow sensor (tests: an SFM3300 on a mock bus).
    pub fn with_flow_sensor(cfg: LinuxConfig, factory: FlowFactory) -> Self {
        Self { cfg, factory, dev: None }
    }

    #[inline]
    fn adc_mv(a: &Adc) -> Result<f64, BackendError> {
        let mut buf = [0u8; 32];
        let n = a.file.read_at(&mut buf, 0).map_err(|e| BackendError::io("IIO read", &e))?;
        let raw = parse_int(&buf[..n]).ok_or(BackendError::new(ErrorKind::Sensor, "IIO raw value is not an integer"))?;
        Ok(raw as f64 * a.scale_mv)
    }
}

impl Backend for LinuxBackend {
    fn name(&self) -> &'static str {
        "linux"
    }
    fn configure(&mut self, _ts_s: f64) -> Result<(), BackendError> {
        let c = &self.cfg;
        if c.pwm_period_ns == 0 {
            return Err(BackendError::new(ErrorKind::Config, "runtime.linux.pwm_period_ns must be positive"));
        }
        let pwm = c.pwm_chip.join(format!("pwm{}", c.pwm_channel));
        if !pwm.exists() {
            write_text(&c.pwm_chip.join("export"), &format!("{}\n", c.pwm_channel), "PWM export")?;
        }
        write_text(&pwm.join("duty_cycle"), "0\n", "PWM duty_cycle")?;
        write_text(&pwm.join("period"), &format!("{}\n", c.pwm_period_ns), "PWM period")?;
        let duty = open_rw(&pwm.join("duty_cycle"), "PWM duty_cycle")?;
        let enable = open_rw(&pwm.join("enable"), "PWM enable")?;
        let direction = open_rw(&c.direction_gpio, "direction GPIO")?;
        let enable_line = match &c.enable_gpio {
            Some(p) => Some(open_rw(p, "enable GPIO")?),
            None => None,
        };
        let cal = c.calibration;
        let mut adc = Vec::with_capacity(3);
        for (ch, cal) in [(c.p_aw_channel, cal.p_aw), (c.p_bel_channel, cal.p_bel), (c.h_channel, cal.h)] {
            let p = c.iio_device.join(format!("in_voltage{ch}_raw"));
            let file = File::open(&p).map_err(|e| BackendError::owned(ErrorKind::Config, format!("IIO channel {}: {e}", p.display())))?;
            adc.push(Adc { file, scale_mv: read_scale(&c.iio_device, ch)?, cal });
        }
        let adc: [Adc; 3] = match adc.try_into() {
            Ok(a) => a,
            Err(_) => return Err(BackendError::new(ErrorKind::Config, "three IIO channels expected")),
        };
        let flow = (self.factory)(c)?;
        super::supervisor::register_emergency_fd(duty.as_raw_fd());
        super::supervisor::register_emergency_fd(enable.as_raw_fd());
        if let Some(f) = &enable_line {
            super::supervisor::register_emergency_fd(f.as_raw_fd());
        }
        self.dev = Some(Open { duty, enable, direction, enable_line, adc, flow, last_dir: None, last_enable: None });
        Ok(())
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        let d = self.dev.as_mut().ok_or(NOT_CONFIGURED)?;
        put(&d.duty, b"0\n", "PWM duty_cycle")?;
        put(&d.enable, b"0\n", "PWM enable")?;
        if let Some(f) = &d.enable_line {
            put(f, b"0\n", "enable GPIO")?;
        }
        d.last_enable = Some(false);
        d.flow.start()
    }
    #[inline]
    fn read(&mut self, _t_s: f64) -> Result<Reading, BackendError> {
        let d = self.dev.as_mut().ok_or(NOT_CONFIGURED)?;
        let p_aw = d.adc[0].cal.apply(Self::adc_mv(&d.adc[0])?);
        let p_bel = d.adc[1].cal.apply(Self::adc_mv(&d.adc[1])?);
        let h = d.adc[2].cal.apply(Self::adc_mv(&d.adc[2])?);
        let flow = self.cfg.calibration.flow.apply(d.flow.read_lps()?);
        Ok(Reading {
            sensors: Sensors { p_aw_pa: units::hpa(p_aw), p_bel_pa: units::hpa(p_bel), flow_m3ps: units::lps(flow), h_m: units::mm(h) },
            fresh: true,
            ..Reading::default()
        })
    }
    #[inline]
    fn write(&mut self, cmd: &PwmCommand) -> Result<(), BackendError> {
        let period = self.cfg.pwm_period_ns;
        let d = self.dev.as_mut().ok_or(NOT_CONFIGURED)?;
        let duty = if cmd.enable && cmd.duty.is_finite() { cmd.duty.clamp(-1.0, 1.0) } else { 0.0 };
        let up = duty >= 0.0;
        if d.last_dir != Some(up) {
            put(&d.direction, if up { b"1\n" } else { b"0\n" }, "direction GPIO")?;
            d.last_dir = Some(up);
        }
        let ns = (duty.abs() * period as f64).round() as u64;
        let mut buf = [0u8; 24];
        put(&d.duty, decimal(ns.min(period), &mut buf), "PWM duty_cycle")?;
        if d.last_enable != Some(cmd.enable) {
            let t: &[u8] = if cmd.enable { b"1\n" } else { b"0\n" };
            put(&d.enable, t, "PWM enable")?;
            if let Some(f) = &d.enable_line {
                put(f, t, "enable GPIO")?;
            }
            d.last_enable = Some(cmd.enable);
        }
        Ok(())
    }
    fn safe_stop(&mut self) -> Result<(), BackendError> {
        let Some(d) = self.dev.as_mut() else { return Ok(()) };
        let r1 = put(&d.duty, b"0\n", "PWM duty_cycle");
        let r2 = put(&d.enable, b"0\n", "PWM enable");
        let r3 = match &d.enable_line {
            Some(f) => put(f, b"0\n", "enable GPIO"),
            None => Ok(()),
        };
        d.last_enable = Some(false);
        r1.and(r2).and(r3)
    }
    fn deactivate(&mut self) -> Result<(), BackendError> {
        super::supervisor::clear_emergency_fds();
        self.dev = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction};

    fn tree() -> (tempfile::TempDir, LinuxConfig) {
        let d = tempfile::tempdir().unwrap();
        let root = d.path();
        let pwm = root.join("pwmchip0/pwm0");
        std::fs::create_dir_all(&pwm).unwrap();
        for f in ["period", "duty_cycle", "enable"] {
            std::fs::write(pwm.join(f), "0\n").unwrap();
        }
        std::fs::write(root.join("pwmchip0/export"), "").unwrap();
        std::fs::write(root.join("gpio17_value"), "0\n").unwrap();
        std::fs::write(root.join("gpio27_value"), "0\n").unwrap();
        let iio = root.join("iio:device0");
        std::fs::create_dir_all(&iio).unwrap();
        std::fs::write(iio.join("in_voltage0_raw"), "2048\n").unwrap();
        std::fs::write(iio.join("in_voltage1_raw"), "1000\n").unwrap();
        std::fs::write(iio.join("in_voltage2_raw"), "1660\n").unwrap();
        std::fs::write(iio.join("in_voltage_scale"), "0.5\n").unwrap();
        std::fs::write(iio.join("in_voltage2_scale"), "0.25\n").unwrap();
        let cfg = LinuxConfig {
            pwm_chip: "pwmchip0".into(),
            direction_gpio: "gpio17_value".into(),
            enable_gpio: Some("gpio27_value".into()),
            iio_device: "iio:device0".into(),
            calibration: Calibrations {
                p_aw: Calibration { gain: 0.01, offset: -5.0 },
                p_bel: Calibration { gain: 0.02, offset: 0.0 },
                h: Calibration { gain: 0.04, offset: 0.0 },
                flow: Calibration { gain: 2.0, offset: 0.1 },
            },
            ..LinuxConfig::default()
        };
        let mut cfg = cfg;
        cfg.resolve_relative(root);
        (d, cfg)
    }

    fn sfm_frame(raw: u16) -> Vec<u8> {
        let b = raw.to_be_bytes();
        vec![b[0], b[1], super::super::sfm3300::crc8(&b)]
    }

    fn text(p: &Path) -> String {
        std::fs::read_to_string(p).unwrap().trim().to_string()
    }

    #[test]
    fn writes_duty_direction_enable_and_scales_readings() {
        let (d, cfg) = tree();
        let root = d.path().to_path_buf();
        let expect = vec![
            Transaction::write(0x40, vec![0x10, 0x00]),
            Transaction::read(0x40, sfm_frame(0)),
            Transaction::read(0x40, sfm_frame(32768 + 1800)), // 15 slm = 0.25 L/s
        ];
        let mock = Mock::new(&expect);
        let mut slot = Some(mock.clone());
        let factory: FlowFactory = Box::new(move |_c| {
            let m = slot.take().ok_or(BackendError::new(ErrorKind::State, "configured twice"))?;
            Ok(Box::new(Sfm3300::new(m)) as Box<dyn FlowSensor + Send>)
        });
        let mut b = LinuxBackend::with_flow_sensor(cfg, factory);
        b.configure(1e-3).unwrap();
        b.activate().unwrap();
        let pwm = root.join("pwmchip0/pwm0");
        assert_eq!(text(&pwm.join("period")), "50000");
        assert_eq!(text(&pwm.join("duty_cycle")), "0");
        assert_eq!(text(&pwm.join("enable")), "0");

        let r = b.read(0.0).unwrap();
        // p_aw: 2048 · 0.5 mV = 1024 mV → 0.01·1024 − 5 = 5.24 hPa
        assert!((r.sensors.p_aw_pa - 524.0).abs() < 1e-9, "{:?}", r.sensors);
        assert!((r.sensors.p_bel_pa - 1000.0).abs() < 1e-9);
        // h: 1660 · 0.25 mV (own scale) = 415 mV → 16.6 mm
        assert!((r.sensors.h_m - 16.6e-3).abs() < 1e-12);
        // flow: 15 slm = 0.25 L/s → 2·0.25 + 0.1 = 0.6 L/s
        assert!((r.sensors.flow_m3ps - 0.6e-3).abs() < 1e-12);

        b.write(&PwmCommand { duty: 0.5, enable: true }).unwrap();
        assert_eq!(text(&pwm.join("duty_cycle")), "25000");
        assert_eq!(text(&pwm.join("enable")), "1");
        assert_eq!(text(&root.join("gpio17_value")), "1");
        assert_eq!(text(&root.join("gpio27_value")), "1");
        b.write(&PwmCommand { duty: -0.25, enable: true }).unwrap();
        assert_eq!(text(&pwm.join("duty_cycle")), "12500");
        assert_eq!(text(&root.join("gpio17_value")), "0");
        b.write(&PwmCommand { duty: f64::NAN, enable: true }).unwrap();
        assert_eq!(text(&pwm.join("duty_cycle")), "0");
        b.write(&PwmCommand { duty: 0.9, enable: true }).unwrap();
        b.safe_stop().unwrap();
        assert_eq!(text(&pwm.join("duty_cycle")), "0");
        assert_eq!(text(&pwm.join("enable")), "0");
        assert_eq!(text(&root.join("gpio27_value")), "0");
        b.deactivate().unwrap();
        let mut m = mock;
        m.done();
    }

    #[test]
    fn missing_paths_are_config_errors() {
        let (_d, mut cfg) = tree();
        cfg.iio_device = "/nonexistent/iio:device9".into();
        let factory: FlowFactory = Box::new(|_c| Err(BackendError::new(ErrorKind::Config, "no flow sensor")));
        let mut b = LinuxBackend::with_flow_sensor(cfg, factory);
        let e = b.configure(1e-3).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Config);
        assert!(e.message.contains("iio:device9"), "{e}");
    }

    #[test]
    fn integer_parsing() {
        assert_eq!(parse_int(b"2048\n"), Some(2048));
        assert_eq!(parse_int(b"-12"), Some(-12));
        assert_eq!(parse_int(b"12a"), None);
        assert_eq!(parse_int(b""), None);
        let mut buf = [0u8; 24];
        assert_eq!(decimal(0, &mut buf), b"0\n");
        assert_eq!(decimal(25000, &mut buf), b"25000\n");
    }
}
