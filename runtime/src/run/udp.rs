//! The `udp` backend and the bridge protocol, documented for implementers
//! in `docs/udp-protocol.md`: version 2 (default) authenticates every frame
//! with HMAC-SHA256 under a pre-shared key and a per-session key from a
//! nonce exchange ([`super::auth`]); version 1 (CRC-32 only, no
//! authentication) only behind `[runtime.udp] insecure = true`.
//!
//! The host (this runtime) is the master clock: every cycle it sends one
//! [`CommandFrame`] to the bridge and, at the start of the next cycle,
//! reads every valid [`SensorFrame`] the bridge sent back: each one goes to
//! the supervisor (`Backend::read_each`), the newest is the reading. A
//! frame is trusted only if it has the exact length, the magic, version and
//! type, a correct CRC-32 (v1) or tag (v2), the configured source address,
//! a sequence number newer than the last accepted one and inside the window
//! ([`SEQ_SLACK`]) and an `echo_seq` of a command that was sent; anything
//! else is dropped and counted (never an error, never a panic). Each
//! accepted frame carries its echo age and the enable of the command it
//! answers, for the supervisor's stale-data and ENABLED checks. A cycle without a new frame repeats the
//! last values with `fresh = false`; the supervisor stops the run after too
//! many in a row. All multi-byte fields are little-endian; sensor values are
//! IEEE-754 `f32` in SI units.

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use serde::Deserialize;

use super::auth::{self, HmacSha256, Key, NONCE_LEN, TAG_LEN};
use super::backend::{Backend, BackendError, BackendStats, ErrorKind, PwmCommand, Reading, Sensors};

/// `"TL"` little-endian.
pub const MAGIC: u16 = 0x4C54;
/// Protocol version 1 (CRC-32, unauthenticated; `insecure` only).
pub const VERSION: u8 = 1;
/// Protocol version 2 (HMAC-SHA256 tags, session nonces).
pub const VERSION_2: u8 = 2;
/// Frame type (v2): HELLO answer (bridge → host).
pub const TYPE_HELLO_ACK: u8 = 0x03;
/// Frame type (v2): HELLO (host → bridge).
pub const TYPE_HELLO: u8 = 0x04;
/// v2 lengths, bytes: the v1 body without its CRC, then a 16-byte tag.
pub const SENSOR_LEN_V2: usize = 40 + TAG_LEN;
pub const COMMAND_LEN_V2: usize = 24 + TAG_LEN;
/// v2 HELLO: header, seq, time_us, host nonce, tag (under the long-term key).
pub const HELLO_LEN: usize = 32 + TAG_LEN;
/// v2 HELLO answer: a sensor body, the host's and the bridge's nonce, tag.
pub const HELLO_ACK_LEN: usize = 40 + 2 * NONCE_LEN + TAG_LEN;
/// Slack of the sequence window: a sensor frame's `seq` may advance by at
/// most the number of commands sent since the last accepted frame plus this
/// (a bridge answers each command at most once).
pub const SEQ_SLACK: u32 = 8;
/// Frame type: sensors (bridge → host).
pub const TYPE_SENSOR: u8 = 0x01;
/// Frame type: command (host → bridge).
pub const TYPE_COMMAND: u8 = 0x02;
/// Length of a sensor frame, bytes.
pub const SENSOR_LEN: usize = 44;
/// Length of a command frame, bytes.
pub const COMMAND_LEN: usize = 28;

/// Command flags.
pub mod flags {
    /// Output stage enabled (else PWM 0 regardless of the duty).
    pub const ENABLE: u8 = 1 << 0;
    /// Go to the safe state (PWM 0, enable off) and stay there until a HELLO.
    pub const SAFE_STOP: u8 = 1 << 1;
    /// Handshake: answer with a sensor frame, apply nothing, latch the sender
    /// as the host.
    pub const HELLO: u8 = 1 << 2;
}

const fn crc32_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}
static CRC_TABLE: [u32; 256] = crc32_table();

/// CRC-32 (IEEE 802.3 / ISO-HDLC: reflected polynomial 0xEDB88320, initial
/// value 0xFFFFFFFF, final XOR 0xFFFFFFFF; `crc32(b"123456789") = 0xCBF43926`).
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c = CRC_TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

/// Why a frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    Length,
    Crc,
    Magic,
    Version,
    Type,
    /// The tag does not verify (protocol v2): wrong key, wrong session, forged.
    Auth,
}

/// Sensor frame (bridge → host), 44 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFrame {
    /// The bridge's frame counter (+1 per frame sent).
    pub seq: u32,
    /// The bridge's monotonic time of the sample, µs.
    pub timestamp_us: u64,
    /// Sequence number of the last command the bridge applied.
    pub echo_seq: u32,
    /// Status flags ([`super::backend::status`]).
    pub status: u16,
    /// Airway pressure, Pa.
    pub p_aw_pa: f32,
    /// Bellow pressure, Pa.
    pub p_bel_pa: f32,
    /// Flow, m³/s, positive into the lung.
    pub flow_m3ps: f32,
    /// Plate height above the lower end stop, m.
    pub h_m: f32,
}

/// Command frame (host → bridge), 28 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CommandFrame {
    /// The host's command counter (+1 per frame sent).
    pub seq: u32,
    /// The host's monotonic time of sending, µs.
    pub timestamp_us: u64,
    /// Duty in [-1, 1].
    pub duty: f32,
    /// [`flags`].
    pub flags: u8,
}

/// The 4-byte header of every frame: magic, protocol `version`, frame `kind`.
fn header(buf: &mut [u8], version: u8, kind: u8) {
    buf[0..2].copy_from_slice(&MAGIC.to_le_bytes());
    buf[2] = version;
    buf[3] = kind;
}

/// The header's fields, checked after the frame's CRC or tag.
fn check_header(buf: &[u8], version: u8, kind: u8) -> Result<(), FrameError> {
    if u16::from_le_bytes([buf[0], buf[1]]) != MAGIC {
        return Err(FrameError::Magic);
    }
    if buf[2] != version {
        return Err(FrameError::Version);
    }
    if buf[3] != kind {
        return Err(FrameError::Type);
    }
    Ok(())
}

/// A v1 frame of `len` bytes: its length, its CRC-32 (the last 4 bytes),
/// then its header.
fn check(buf: &[u8], len: usize, kind: u8) -> Result<(), FrameError> {
    if buf.len() != len {
        return Err(FrameError::Length);
    }
    let crc = u32::from_le_bytes([buf[len - 4], buf[len - 3], buf[len - 2], buf[len - 1]]);
    if crc32(&buf[..len - 4]) != crc {
        return Err(FrameError::Crc);
    }
    check_header(buf, VERSION, kind)
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}
fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_bits(u32_at(b, i))
}
fn u64_at(b: &[u8], i: usize) -> u64 {
    u32_at(b, i) as u64 | (u32_at(b, i + 4) as u64) << 32
}

impl SensorFrame {
    pub fn encode(&self) -> [u8; SENSOR_LEN] {
        let mut b = [0u8; SENSOR_LEN];
        header(&mut b, VERSION, TYPE_SENSOR);
        put_sensor_body(&mut b, self);
        let crc = crc32(&b[..SENSOR_LEN - 4]);
        b[SENSOR_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }
    /// Decode and check a datagram. Never panics, whatever the bytes.
    pub fn decode(b: &[u8]) -> Result<Self, FrameError> {
        check(b, SENSOR_LEN, TYPE_SENSOR)?;
        Ok(sensor_body(b))
    }
    pub fn sensors(&self) -> Sensors {
        Sensors { p_aw_pa: self.p_aw_pa as f64, p_bel_pa: self.p_bel_pa as f64, flow_m3ps: self.flow_m3ps as f64, h_m: self.h_m as f64 }
    }
}

impl CommandFrame {
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        header(&mut b, VERSION, TYPE_COMMAND);
        b[4..8].copy_from_slice(&self.seq.to_le_bytes());
        b[8..16].copy_from_slice(&self.timestamp_us.to_le_bytes());
        b[16..20].copy_from_slice(&self.duty.to_le_bytes());
        b[20] = self.flags;
        let crc = crc32(&b[..COMMAND_LEN - 4]);
        b[COMMAND_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }
    /// Decode and check a datagram. Never panics, whatever the bytes.
    pub fn decode(b: &[u8]) -> Result<Self, FrameError> {
        check(b, COMMAND_LEN, TYPE_COMMAND)?;
        Ok(Self { seq: u32_at(b, 4), timestamp_us: u64_at(b, 8), duty: f32_at(b, 16), flags: b[20] })
    }
}

/// Whether sequence number `new` is after `last` (serial-number arithmetic,
/// so the 32-bit counter may wrap).
#[inline]
pub fn seq_newer(new: u32, last: u32) -> bool {
    (new.wrapping_sub(last) as i32) > 0
}

/// Whether `new` is after `last` by at most `window` (a sequence number that
/// jumps further is not trusted: it cannot be the peer's next frame).
#[inline]
pub fn seq_in_window(new: u32, last: u32, window: u32) -> bool {
    let d = new.wrapping_sub(last);
    d >= 1 && d <= window
}

/// A datagram on the wire (the longest frame fits).
#[derive(Clone, Copy)]
pub struct Wire {
    buf: [u8; HELLO_ACK_LEN],
    len: usize,
}

impl Wire {
    pub fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }
    /// Flip one bit of the frame body (fault injection): byte `j` modulo
    /// the body length, so the CRC or tag no longer matches.
    pub fn corrupt(&mut self, j: usize) {
        let body = self.len.saturating_sub(4).max(1);
        self.buf[j % body] ^= 0x04;
    }
    fn from(b: &[u8]) -> Wire {
        let mut w = Wire { buf: [0; HELLO_ACK_LEN], len: b.len() };
        w.buf[..b.len()].copy_from_slice(b);
        w
    }
}

fn check_v2(buf: &[u8], len: usize, kind: u8, mac: &HmacSha256) -> Result<(), FrameError> {
    if buf.len() != len {
        return Err(FrameError::Length);
    }
    if !auth::verify(mac, &buf[..len - TAG_LEN], &buf[len - TAG_LEN..]) {
        return Err(FrameError::Auth);
    }
    check_header(buf, VERSION_2, kind)
}

fn put_sensor_body(b: &mut [u8], f: &SensorFrame) {
    b[4..8].copy_from_slice(&f.seq.to_le_bytes());
    b[8..16].copy_from_slice(&f.timestamp_us.to_le_bytes());
    b[16..20].copy_from_slice(&f.echo_seq.to_le_bytes());
    b[20..22].copy_from_slice(&f.status.to_le_bytes());
    b[24..28].copy_from_slice(&f.p_aw_pa.to_le_bytes());
    b[28..32].copy_from_slice(&f.p_bel_pa.to_le_bytes());
    b[32..36].copy_from_slice(&f.flow_m3ps.to_le_bytes());
    b[36..40].copy_from_slice(&f.h_m.to_le_bytes());
}

fn sensor_body(b: &[u8]) -> SensorFrame {
    SensorFrame {
        seq: u32_at(b, 4),
        timestamp_us: u64_at(b, 8),
        echo_seq: u32_at(b, 16),
        status: u16::from_le_bytes([b[20], b[21]]),
        p_aw_pa: f32_at(b, 24),
        p_bel_pa: f32_at(b, 28),
        flow_m3ps: f32_at(b, 32),
        h_m: f32_at(b, 36),
    }
}

fn nonce_at(b: &[u8], i: usize) -> [u8; NONCE_LEN] {
    let mut n = [0u8; NONCE_LEN];
    n.copy_from_slice(&b[i..i + NONCE_LEN]);
    n
}

/// The framing of one side of a link: v1 (CRC) or v2 (tags under the
/// long-term key for the HELLO exchange and under the session key after it).
#[derive(Clone)]
// The keyed states are a few hundred bytes; one Link per backend, never
// moved in the loop: boxing would only add an indirection per frame.
#[allow(clippy::large_enum_variant)]
pub enum Link {
    /// Protocol v1: CRC-32 only, no authentication (`insecure`).
    V1,
    /// Protocol v2.
    V2 { long: HmacSha256, session: Option<HmacSha256> },
}

impl Link {
    /// A v2 link with `key`, before the HELLO exchange.
    pub fn v2(key: &Key) -> Link {
        Link::V2 { long: key.mac(), session: None }
    }
    pub fn version(&self) -> u8 {
        match self {
            Link::V1 => VERSION,
            Link::V2 { .. } => VERSION_2,
        }
    }
    /// Start the session of nonces `host`, `bridge` (v2; no-op for v1).
    pub fn start_session(&mut self, host: &[u8; NONCE_LEN], bridge: &[u8; NONCE_LEN]) {
        if let Link::V2 { long, session } = self {
            *session = Some(auth::session_mac(long, host, bridge));
        }
    }
    fn session(long: &HmacSha256, session: &Option<HmacSha256>) -> HmacSha256 {
        // Before a session exists, frames are tagged with the long-term key,
        // which the peer refuses for session frames: harmless, never trusted.
        session.as_ref().unwrap_or(long).clone()
    }
    pub fn encode_command(&self, c: &CommandFrame) -> Wire {
        match self {
            Link::V1 => Wire::from(&c.encode()),
            Link::V2 { long, session } => {
                let mut b = [0u8; COMMAND_LEN_V2];
                header(&mut b, VERSION_2, TYPE_COMMAND);
                b[4..8].copy_from_slice(&c.seq.to_le_bytes());
                b[8..16].copy_from_slice(&c.timestamp_us.to_le_bytes());
                b[16..20].copy_from_slice(&c.duty.to_le_bytes());
                // HELLO is a frame type of its own in v2, never a flag.
                b[20] = c.flags & !flags::HELLO;
                let t = auth::tag(&Self::session(long, session), &b[..24]);
                b[24..].copy_from_slice(&t);
                Wire::from(&b)
            }
        }
    }
    pub fn decode_command(&self, b: &[u8]) -> Result<CommandFrame, FrameError> {
        match self {
            Link::V1 => CommandFrame::decode(b),
            Link::V2 { long, session } => {
                let Some(s) = session else { return Err(FrameError::Auth) };
                let _ = long;
                check_v2(b, COMMAND_LEN_V2, TYPE_COMMAND, s)?;
                if b[20] & flags::HELLO != 0 {
                    return Err(FrameError::Type);
                }
                Ok(CommandFrame { seq: u32_at(b, 4), timestamp_us: u64_at(b, 8), duty: f32_at(b, 16), flags: b[20] })
            }
        }
    }
    pub fn encode_sensor(&self, f: &SensorFrame) -> Wire {
        match self {
            Link::V1 => Wire::from(&f.encode()),
            Link::V2 { long, session } => {
                let mut b = [0u8; SENSOR_LEN_V2];
                header(&mut b, VERSION_2, TYPE_SENSOR);
                put_sensor_body(&mut b, f);
                let t = auth::tag(&Self::session(long, session), &b[..40]);
                b[40..].copy_from_slice(&t);
                Wire::from(&b)
            }
        }
    }
    pub fn decode_sensor(&self, b: &[u8]) -> Result<SensorFrame, FrameError> {
        match self {
            Link::V1 => SensorFrame::decode(b),
            Link::V2 { session, .. } => {
                let Some(s) = session else { return Err(FrameError::Auth) };
                check_v2(b, SENSOR_LEN_V2, TYPE_SENSOR, s)?;
                Ok(sensor_body(b))
            }
        }
    }
    /// The host's HELLO (v1: a command frame with the HELLO flag; v2: its
    /// own frame with the host's nonce, under the long-term key).
    pub fn encode_hello(&self, seq: u32, timestamp_us: u64, host_nonce: &[u8; NONCE_LEN]) -> Wire {
        match self {
            Link::V1 => Wire::from(&CommandFrame { seq, timestamp_us, duty: 0.0, flags: flags::HELLO }.encode()),
            Link::V2 { long, .. } => {
                let mut b = [0u8; HELLO_LEN];
                header(&mut b, VERSION_2, TYPE_HELLO);
                b[4..8].copy_from_slice(&seq.to_le_bytes());
                b[8..16].copy_from_slice(&timestamp_us.to_le_bytes());
                b[16..32].copy_from_slice(host_nonce);
                let t = auth::tag(long, &b[..32]);
                b[32..].copy_from_slice(&t);
                Wire::from(&b)
            }
        }
    }
    /// A v2 HELLO: its seq and the host's nonce.
    pub fn decode_hello(&self, b: &[u8]) -> Result<(u32, [u8; NONCE_LEN]), FrameError> {
        match self {
            Link::V1 => Err(FrameError::Version),
            Link::V2 { long, .. } => {
                check_v2(b, HELLO_LEN, TYPE_HELLO, long)?;
                Ok((u32_at(b, 4), nonce_at(b, 16)))
            }
        }
    }
    /// The bridge's answer to a HELLO (v1: a sensor frame; v2: a sensor body
    /// with both nonces, under the long-term key).
    pub fn encode_hello_ack(&self, f: &SensorFrame, host_nonce: &[u8; NONCE_LEN], bridge_nonce: &[u8; NONCE_LEN]) -> Wire {
        match self {
            Link::V1 => Wire::from(&f.encode()),
            Link::V2 { long, .. } => {
                let mut b = [0u8; HELLO_ACK_LEN];
                header(&mut b, VERSION_2, TYPE_HELLO_ACK);
                put_sensor_body(&mut b, f);
                b[40..56].copy_from_slice(host_nonce);
                b[56..72].copy_from_slice(bridge_nonce);
                let t = auth::tag(long, &b[..72]);
                b[72..].copy_from_slice(&t);
                Wire::from(&b)
            }
        }
    }
    /// A HELLO answer for `host_nonce` (v2: any other nonce is refused as
    /// [`FrameError::Auth`], so answers to an older HELLO do not count):
    /// the frame and the bridge's nonce.
    pub fn decode_hello_ack(&self, b: &[u8], host_nonce: &[u8; NONCE_LEN]) -> Result<(SensorFrame, [u8; NONCE_LEN]), FrameError> {
        match self {
            Link::V1 => Ok((SensorFrame::decode(b)?, [0; NONCE_LEN])),
            Link::V2 { long, .. } => {
                check_v2(b, HELLO_ACK_LEN, TYPE_HELLO_ACK, long)?;
                if &nonce_at(b, 40) != host_nonce {
                    return Err(FrameError::Auth);
                }
                Ok((sensor_body(b), nonce_at(b, 56)))
            }
        }
    }
}

/// `[runtime.udp]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UdpConfig {
    /// Local address to bind.
    pub bind: String,
    /// The bridge's address; frames from any other address are dropped.
    pub bridge: String,
    /// How long `activate` waits for the bridge's first frame, s.
    pub handshake_timeout: f64,
    /// The pre-shared key's file (protocol v2; mode 0600). Empty = none.
    pub key_file: String,
    /// Protocol v1 without authentication (no key; a spoofed datagram can
    /// steer the plate): only for bridges that cannot do v2.
    pub insecure: bool,
}

impl Default for UdpConfig {
    fn default() -> Self {
        Self { bind: "0.0.0.0:0".into(), bridge: "127.0.0.1:5005".into(), handshake_timeout: 1.0, key_file: String::new(), insecure: false }
    }
}

impl UdpConfig {
    /// The link this configuration asks for: v2 with the key file's key, or
    /// v1 when `insecure`. The error names the key and the file, never the key.
    pub fn link(&self) -> Result<Link, String> {
        match (self.insecure, self.key_file.is_empty()) {
            (true, true) => Ok(Link::V1),
            (true, false) => Err("runtime.udp: insecure = true (protocol v1) and a key_file (protocol v2) exclude each other".into()),
            (false, true) => Err("runtime.udp.key_file: protocol v2 needs a pre-shared key file (hex, mode 0600, docs/udp-protocol.md); runtime.udp.insecure = true selects the unauthenticated v1".into()),
            (false, false) => Key::load(std::path::Path::new(&self.key_file)).map(|k| Link::v2(&k)).map_err(|e| format!("runtime.udp.key_file: {e}")),
        }
    }
}

/// The UDP bridge backend.
pub struct UdpBackend {
    cfg: UdpConfig,
    link: Link,
    sock: Option<UdpSocket>,
    peer: Option<SocketAddr>,
    seq_out: u32,
    /// Enable of the last 128 commands sent, bit i = seq_out − i.
    enable_hist: u128,
    /// Commands sent since the last accepted frame (the sequence window).
    sent_since_rx: u32,
    last_seq_in: Option<u32>,
    last: Reading,
    pending: Option<Reading>,
    stats: BackendStats,
    t0: Instant,
}

const NOT_CONFIGURED: BackendError = BackendError::new(ErrorKind::State, "udp backend used before configure");

impl UdpBackend {
    pub fn new(cfg: UdpConfig) -> Self {
        Self {
            cfg,
            link: Link::V1,
            sock: None,
            peer: None,
            seq_out: 0,
            enable_hist: 0,
            sent_since_rx: 0,
            last_seq_in: None,
            last: Reading::default(),
            pending: None,
            stats: BackendStats::default(),
            t0: Instant::now(),
        }
    }
    /// Local address after `configure` (for tests).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.sock.as_ref().and_then(|s| s.local_addr().ok())
    }
    /// The protocol version in use (after `configure`).
    pub fn version(&self) -> u8 {
        self.link.version()
    }

    fn send_wire(&mut self, w: &Wire, enable: bool) -> Result<(), BackendError> {
        let (Some(sock), Some(peer)) = (self.sock.as_ref(), self.peer) else { return Err(NOT_CONFIGURED) };
        self.enable_hist = self.enable_hist << 1 | enable as u128;
        self.sent_since_rx = self.sent_since_rx.saturating_add(1);
        match sock.send_to(w.bytes(), peer) {
            Ok(_) => {
                self.stats.commands_sent += 1;
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Err(BackendError::new(ErrorKind::Io, "udp send buffer full")),
            Err(e) => Err(BackendError::io("udp send", &e)),
        }
    }

    fn send(&mut self, duty: f64, fl: u8) -> Result<(), BackendError> {
        self.seq_out = self.seq_out.wrapping_add(1);
        let f = CommandFrame { seq: self.seq_out, timestamp_us: self.t0.elapsed().as_micros() as u64, duty: duty as f32, flags: fl };
        let w = self.link.encode_command(&f);
        self.send_wire(&w, fl & flags::ENABLE != 0)
    }

    fn send_hello(&mut self, host_nonce: &[u8; NONCE_LEN]) -> Result<(), BackendError> {
        self.seq_out = self.seq_out.wrapping_add(1);
        let w = self.link.encode_hello(self.seq_out, self.t0.elapsed().as_micros() as u64, host_nonce);
        self.send_wire(&w, false)
    }

    /// Sequence window and echo of an authentic frame; the reading it gives,
    /// or None (dropped and counted).
    fn accept(&mut self, f: &SensorFrame) -> Option<Reading> {
        if let Some(last) = self.last_seq_in {
            if !seq_newer(f.seq, last) {
                self.stats.dropped_stale += 1;
                return None;
            }
            if !seq_in_window(f.seq, last, self.sent_since_rx.saturating_add(SEQ_SLACK)) {
                self.stats.dropped_window += 1;
                return None;
            }
        }
        // echo_seq must name a command that was sent: age in 0 … seq_out.
        let age = self.seq_out.wrapping_sub(f.echo_seq);
        if (age as i32) < 0 {
            self.stats.dropped_window += 1;
            return None;
        }
        self.last_seq_in = Some(f.seq);
        self.sent_since_rx = 0;
        self.stats.frames_ok += 1;
        let echo_enable = (age < 128).then(|| (self.enable_hist >> age) & 1 == 1);
        Some(Reading { sensors: f.sensors(), fresh: true, status: f.status, missed_in_row: 0, echo_age: Some(age), echo_enable })
    }

    /// Drain the socket: every accepted frame but the newest goes to
    /// `earlier` (oldest first); returns the newest. Allocation-free.
    fn drain(&mut self, earlier: &mut dyn FnMut(&Reading)) -> Result<Option<Reading>, BackendError> {
        let mut newest: Option<Reading> = self.pending.take();
        let mut buf = [0u8; 256];
        loop {
            let sock = self.sock.as_ref().ok_or(NOT_CONFIGURED)?;
            match sock.recv_from(&mut buf) {
                Ok((n, src)) => {
                    if Some(src) != self.peer {
                        self.stats.dropped_source += 1;
                        continue;
                    }
                    match self.link.decode_sensor(&buf[..n]) {
                        Ok(f) => {
                            if let Some(r) = self.accept(&f) {
                                if let Some(prev) = newest.replace(r) {
                                    earlier(&prev);
                                }
                            }
                        }
                        Err(e) => self.count(e),
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                // ICMP port unreachable etc. surface as errors on Linux: the
                // bridge is gone for now; treat as "nothing received".
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => break,
                Err(e) => return Err(BackendError::io("udp receive", &e)),
            }
        }
        Ok(newest)
    }

    fn count(&mut self, e: FrameError) {
        match e {
            FrameError::Crc => self.stats.dropped_crc += 1,
            FrameError::Auth => self.stats.dropped_auth += 1,
            _ => self.stats.dropped_malformed += 1,
        }
    }

    /// The HELLO exchange; the first reading. v2: a fresh host nonce per
    /// attempt, and only the answer naming the latest one starts the session.
    fn handshake(&mut self) -> Result<Reading, BackendError> {
        let timeout = Duration::try_from_secs_f64(self.cfg.handshake_timeout)
            .map_err(|_| BackendError::new(ErrorKind::Config, "runtime.udp.handshake_timeout must be a positive number of seconds"))?;
        let deadline = Instant::now() + timeout;
        let mut next_hello = Instant::now();
        let mut host_nonce = [0u8; NONCE_LEN];
        let mut buf = [0u8; 256];
        while Instant::now() < deadline {
            if Instant::now() >= next_hello {
                if matches!(self.link, Link::V2 { .. }) {
                    host_nonce = auth::nonce().map_err(|e| BackendError::io("reading /dev/urandom for the session nonce", &e))?;
                }
                self.send_hello(&host_nonce)?;
                next_hello = Instant::now() + Duration::from_millis(100);
            }
            loop {
                let sock = self.sock.as_ref().ok_or(NOT_CONFIGURED)?;
                match sock.recv_from(&mut buf) {
                    Ok((n, src)) => {
                        if Some(src) != self.peer {
                            self.stats.dropped_source += 1;
                            continue;
                        }
                        match self.link.decode_hello_ack(&buf[..n], &host_nonce) {
                            Ok((f, bridge_nonce)) => {
                                if let Some(r) = self.accept(&f) {
                                    self.link.start_session(&host_nonce, &bridge_nonce);
                                    return Ok(r);
                                }
                            }
                            Err(e) => self.count(e),
                        }
                    }
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::ConnectionRefused | std::io::ErrorKind::Interrupted) => break,
                    Err(e) => return Err(BackendError::io("udp receive", &e)),
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        // what did arrive says why: frames the key did not authenticate, a
        // protocol mismatch (CRC/size), or nothing at all
        let st = &self.stats;
        let why = if st.dropped_auth > 0 {
            format!("; {} frame(s) arrived but failed authentication: the pre-shared keys differ (runtime.udp.key_file and the bridge's)", st.dropped_auth)
        } else if st.dropped_crc + st.dropped_malformed > 0 {
            format!(
                "; {} frame(s) arrived but did not decode (bad CRC or size): a protocol mismatch (v1 `insecure` on one side only?)",
                st.dropped_crc + st.dropped_malformed
            )
        } else {
            "; nothing arrived: is the bridge running at that address, and with the same pre-shared key (a v2 bridge \
             ignores a HELLO it cannot authenticate) and protocol version?"
                .to_string()
        };
        Err(BackendError::owned(
            ErrorKind::Timeout,
            format!(
                "no valid frame (protocol v{}) from the bridge {} within {} s{why}",
                self.link.version(),
                self.cfg.bridge,
                self.cfg.handshake_timeout
            ),
        ))
    }
}

impl Backend for UdpBackend {
    fn name(&self) -> &'static str {
        "udp"
    }
    fn configure(&mut self, _ts_s: f64) -> Result<(), BackendError> {
        self.link = self.cfg.link().map_err(|e| BackendError::owned(ErrorKind::Config, e))?;
        let peer = self
            .cfg
            .bridge
            .to_socket_addrs()
            .map_err(|e| BackendError::owned(ErrorKind::Config, format!("runtime.udp.bridge = {:?}: {e}", self.cfg.bridge)))?
            .next()
            .ok_or_else(|| BackendError::owned(ErrorKind::Config, format!("runtime.udp.bridge = {:?} resolves to nothing", self.cfg.bridge)))?;
        let sock = UdpSocket::bind(&self.cfg.bind)
            .map_err(|e| BackendError::owned(ErrorKind::Config, format!("runtime.udp.bind = {:?}: {e}", self.cfg.bind)))?;
        sock.set_nonblocking(true).map_err(|e| BackendError::io("udp set_nonblocking", &e))?;
        self.sock = Some(sock);
        self.peer = Some(peer);
        Ok(())
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        let r = self.handshake()?;
        self.last = r;
        self.pending = Some(r);
        Ok(())
    }
    #[inline]
    fn read(&mut self, t_s: f64) -> Result<Reading, BackendError> {
        self.read_each(t_s, &mut |_| {})
    }
    #[inline]
    fn read_each(&mut self, _t_s: f64, earlier: &mut dyn FnMut(&Reading)) -> Result<Reading, BackendError> {
        match self.drain(earlier)? {
            Some(r) => self.last = r,
            None => {
                self.stats.frames_missed += 1;
                self.last.fresh = false;
                self.last.missed_in_row = self.last.missed_in_row.saturating_add(1);
            }
        }
        Ok(self.last)
    }
    #[inline]
    fn write(&mut self, cmd: &PwmCommand) -> Result<(), BackendError> {
        let fl = if cmd.enable { flags::ENABLE } else { 0 };
        self.send(if cmd.enable { cmd.duty } else { 0.0 }, fl)
    }
    fn safe_stop(&mut self) -> Result<(), BackendError> {
        // UDP may lose a frame: say it three times.
        let mut r = Ok(());
        for _ in 0..3 {
            if let Err(e) = self.send(0.0, flags::SAFE_STOP) {
                r = Err(e);
            }
        }
        r
    }
    fn deactivate(&mut self) -> Result<(), BackendError> {
        self.sock = None;
        Ok(())
    }
    fn stats(&self) -> BackendStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::backend::status;

    #[test]
    fn crc_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn round_trip_and_rejections() {
        let f = SensorFrame { seq: 7, timestamp_us: 123_456_789_012, echo_seq: 6, status: status::ENABLED, p_aw_pa: 500.0, p_bel_pa: 501.0, flow_m3ps: 1e-4, h_m: 0.0166 };
        let b = f.encode();
        assert_eq!(SensorFrame::decode(&b), Ok(f));
        assert_eq!(SensorFrame::decode(&b[..43]), Err(FrameError::Length));
        let mut c = b;
        c[30] ^= 0x10;
        assert_eq!(SensorFrame::decode(&c), Err(FrameError::Crc));
        let cmd = CommandFrame { seq: 9, timestamp_us: 5, duty: -0.25, flags: flags::ENABLE };
        assert_eq!(CommandFrame::decode(&cmd.encode()), Ok(cmd));
        assert_eq!(SensorFrame::decode(&cmd.encode()), Err(FrameError::Length));
        // A command-length datagram with a sensor type but valid CRC → Type.
        let mut x = cmd.encode();
        x[3] = TYPE_SENSOR;
        let crc = crc32(&x[..COMMAND_LEN - 4]);
        x[COMMAND_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(CommandFrame::decode(&x), Err(FrameError::Type));
    }

    /// The example frame of docs/udp-protocol.md (CRC from an independent implementation).
    #[test]
    fn documented_example_frame() {
        let f = CommandFrame { seq: 1, timestamp_us: 0, duty: 0.25, flags: flags::ENABLE }.encode();
        let doc: [u8; 28] = [
            0x54, 0x4C, 0x01, 0x02, 0x01, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00, 0x00, 0x80, 0x3E, 0x01, 0, 0, 0, 0xD3, 0x01, 0xC9, 0xB8,
        ];
        assert_eq!(f, doc);
    }

    #[test]
    fn sequence_wraps() {
        assert!(seq_newer(1, 0));
        assert!(!seq_newer(0, 0));
        assert!(!seq_newer(5, 6));
        assert!(seq_newer(2, u32::MAX - 1));
    }

    /// Random datagrams (and random mutations of valid ones) never panic
    /// the decoders; mutated frames are essentially never accepted.
    #[test]
    fn decoder_fuzz_never_panics() {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let valid = SensorFrame { seq: 1, h_m: 0.01, ..Default::default() }.encode();
        let mut accepted_mutants = 0;
        for i in 0..200_000 {
            let len = (next() % 80) as usize;
            let mut buf = [0u8; 80];
            if i % 2 == 0 {
                for b in buf.iter_mut().take(len) {
                    *b = next() as u8;
                }
                let _ = SensorFrame::decode(&buf[..len]);
                let _ = CommandFrame::decode(&buf[..len]);
            } else {
                let mut m = valid;
                let flips = 1 + next() % 4;
                for _ in 0..flips {
                    let j = (next() % SENSOR_LEN as u64) as usize;
                    m[j] ^= 1 << (next() % 8);
                }
                if m != valid && SensorFrame::decode(&m).is_ok() {
                    accepted_mutants += 1;
                }
            }
        }
        assert_eq!(accepted_mutants, 0);
    }

    fn backend_with_peer(peer: &UdpSocket) -> UdpBackend {
        let mut b = UdpBackend::new(UdpConfig {
            bind: "127.0.0.1:0".into(),
            bridge: peer.local_addr().unwrap().to_string(),
            handshake_timeout: 0.5,
            insecure: true,
            ..Default::default()
        });
        b.configure(1e-3).unwrap();
        b
    }

    #[test]
    fn drops_wrong_source_crc_stale_and_length() {
        let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
        let intruder = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut b = backend_with_peer(&bridge);
        let host = b.local_addr().unwrap();
        let frame = |seq: u32, h: f32| SensorFrame { seq, h_m: h, ..Default::default() }.encode();
        bridge.send_to(&frame(10, 0.010), host).unwrap();
        intruder.send_to(&frame(11, 0.020), host).unwrap(); // wrong source
        let mut bad = frame(12, 0.030);
        bad[36] ^= 1;
        bridge.send_to(&bad, host).unwrap(); // bad CRC
        bridge.send_to(&frame(9, 0.040), host).unwrap(); // stale
        bridge.send_to(&frame(10, 0.041), host).unwrap(); // repeated
        bridge.send_to(&frame(13, 0.050)[..40], host).unwrap(); // wrong length
        std::thread::sleep(Duration::from_millis(20));
        let r = b.read(0.0).unwrap();
        assert!(r.fresh);
        assert_eq!(r.sensors.h_m, 0.010f32 as f64);
        let s = b.stats();
        assert_eq!((s.frames_ok, s.dropped_source, s.dropped_crc, s.dropped_stale, s.dropped_malformed), (1, 1, 1, 2, 1));
        // Nothing new: stale reading, counted as missed.
        let r = b.read(0.001).unwrap();
        assert!(!r.fresh);
        assert_eq!(r.missed_in_row, 1);
        assert_eq!(r.sensors.h_m, 0.010f32 as f64);
        // The newest valid frame wins (within the sequence window: no
        // command was sent, so at most SEQ_SLACK ahead of the last one).
        bridge.send_to(&frame(14, 0.011), host).unwrap();
        bridge.send_to(&frame(15, 0.012), host).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let r = b.read(0.002).unwrap();
        assert_eq!((r.fresh, r.missed_in_row, r.sensors.h_m), (true, 0, 0.012f32 as f64));
    }

    #[test]
    fn commands_on_the_wire() {
        let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
        bridge.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
        let mut b = backend_with_peer(&bridge);
        b.write(&PwmCommand { duty: 0.5, enable: true }).unwrap();
        b.write(&PwmCommand { duty: 0.7, enable: false }).unwrap();
        b.safe_stop().unwrap();
        let mut buf = [0u8; 64];
        let mut got = Vec::new();
        for _ in 0..5 {
            let (n, _) = bridge.recv_from(&mut buf).unwrap();
            got.push(CommandFrame::decode(&buf[..n]).unwrap());
        }
        assert_eq!((got[0].seq, got[0].duty, got[0].flags), (1, 0.5, flags::ENABLE));
        assert_eq!((got[1].seq, got[1].duty, got[1].flags), (2, 0.0, 0));
        assert!(got[2..].iter().all(|c| c.duty == 0.0 && c.flags == flags::SAFE_STOP));
    }

    // ── issue 14: every frame, the window, the echo, protocol v2 ─────────

    /// Two frames in one cycle, the first insane or flagged: the loop's
    /// callback sees the first, the newest is returned; both counted.
    #[test]
    fn every_frame_of_a_burst_is_handed_out() {
        let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut b = backend_with_peer(&bridge);
        let host = b.local_addr().unwrap();
        let f1 = SensorFrame { seq: 1, status: status::SENSOR_FAULT, h_m: 0.040, ..Default::default() };
        let f2 = SensorFrame { seq: 2, h_m: 0.016, ..Default::default() };
        bridge.send_to(&f1.encode(), host).unwrap();
        bridge.send_to(&f2.encode(), host).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let mut seen = Vec::new();
        let r = b.read_each(0.0, &mut |e| seen.push(*e)).unwrap();
        assert_eq!(seen.len(), 1);
        assert_eq!((seen[0].sensors.h_m, seen[0].status), (0.040f32 as f64, status::SENSOR_FAULT));
        assert_eq!(r.sensors.h_m, 0.016f32 as f64);
        assert_eq!(b.stats().frames_ok, 2);
    }

    /// A forged jump of 2³¹ − 16 no longer makes every genuine frame stale:
    /// it lies outside the window and is dropped; an echo of a command never
    /// sent is dropped; the echo age and the echoed enable are reported.
    #[test]
    fn sequence_window_and_echo() {
        let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut b = backend_with_peer(&bridge);
        let host = b.local_addr().unwrap();
        let frame = |seq: u32, echo: u32| SensorFrame { seq, echo_seq: echo, h_m: 0.016, ..Default::default() }.encode();
        let settle = || std::thread::sleep(Duration::from_millis(20));
        b.write(&PwmCommand { duty: 0.1, enable: true }).unwrap(); // seq 1, enable
        b.write(&PwmCommand { duty: 0.0, enable: false }).unwrap(); // seq 2, off
        b.write(&PwmCommand { duty: 0.1, enable: true }).unwrap(); // seq 3, enable
        bridge.send_to(&frame(100, 3), host).unwrap();
        settle();
        let r = b.read(0.0).unwrap();
        assert_eq!((r.fresh, r.echo_age, r.echo_enable), (true, Some(0), Some(true)));
        bridge.send_to(&frame(100u32.wrapping_add((1 << 31) - 16), 3), host).unwrap(); // forged jump
        bridge.send_to(&frame(101, 2), host).unwrap(); // genuine, answers seq 2 (enable off), 1 cycle late
        settle();
        let r = b.read(0.0).unwrap();
        assert_eq!((r.fresh, r.echo_age, r.echo_enable), (true, Some(1), Some(false)));
        assert_eq!(b.stats().dropped_window, 1);
        bridge.send_to(&frame(102, 9), host).unwrap(); // echo of a command never sent
        settle();
        assert!(!b.read(0.0).unwrap().fresh);
        assert_eq!(b.stats().dropped_window, 2);
        // After 20 commands without an answer the window has grown with them.
        for _ in 0..20 {
            b.write(&PwmCommand { duty: 0.1, enable: true }).unwrap();
        }
        bridge.send_to(&frame(125, 23), host).unwrap();
        settle();
        assert_eq!(b.read(0.0).unwrap().echo_age, Some(0));
    }

    /// The test vector of docs/udp-protocol.md, computed there with Python's
    /// `hmac`/`hashlib` (an implementation independent of this one).
    #[test]
    fn v2_test_vector() {
        let key = Key::from_bytes(&(0u8..32).collect::<Vec<_>>()).unwrap();
        let hn: [u8; 16] = std::array::from_fn(|i| 0xA0 + i as u8);
        let bn: [u8; 16] = std::array::from_fn(|i| 0xB0 + i as u8);
        let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02X}")).collect::<Vec<_>>().join(" ");
        let mut host = Link::v2(&key);
        assert_eq!(
            hex(host.encode_hello(1, 0, &hn).bytes()),
            "54 4C 02 04 01 00 00 00 00 00 00 00 00 00 00 00 A0 A1 A2 A3 A4 A5 A6 A7 A8 A9 AA AB AC AD AE AF 72 DE F5 9F 1F 93 4E 35 21 E2 7B 18 BC 3A 9D DC"
        );
        host.start_session(&hn, &bn);
        let cmd = CommandFrame { seq: 2, timestamp_us: 1000, duty: 0.25, flags: flags::ENABLE };
        assert_eq!(
            hex(host.encode_command(&cmd).bytes()),
            "54 4C 02 02 02 00 00 00 E8 03 00 00 00 00 00 00 00 00 80 3E 01 00 00 00 64 C5 C4 74 7C E4 B9 F8 E3 6C BB 84 0D 2A 03 FE"
        );
        let sen = SensorFrame { seq: 1, timestamp_us: 1000, echo_seq: 2, status: 1, p_aw_pa: 500.0, p_bel_pa: 501.0, flow_m3ps: 1e-4, h_m: 0.0166 };
        let w = host.encode_sensor(&sen);
        assert_eq!(
            hex(w.bytes()),
            "54 4C 02 01 01 00 00 00 E8 03 00 00 00 00 00 00 02 00 00 00 01 00 00 00 00 00 FA 43 00 80 FA 43 17 B7 D1 38 B9 FC 87 3C B5 AF 21 F1 1E DC E0 79 9E 5B 5D 0D D8 B2 E4 8F"
        );
        assert_eq!(host.decode_sensor(w.bytes()), Ok(sen));
    }

    /// v2 refuses what v1 would take: a frame without the key (valid CRC or
    /// a tag under another key), a frame of an old session, a HELLO answer
    /// for another nonce, a v1 frame; every bit flip.
    #[test]
    fn v2_refuses_spoofed_replayed_and_mutated_frames() {
        let key = Key::from_bytes(&[7u8; 32]).unwrap();
        let other = Key::from_bytes(&[8u8; 32]).unwrap();
        let (hn, bn, bn2) = ([1u8; 16], [2u8; 16], [3u8; 16]);
        let mut a = Link::v2(&key);
        a.start_session(&hn, &bn);
        let f = SensorFrame { seq: 5, echo_seq: 4, h_m: 0.016, ..Default::default() };
        let good = a.encode_sensor(&f);
        assert_eq!(a.decode_sensor(good.bytes()), Ok(f));
        let mut spoof = Link::v2(&other);
        spoof.start_session(&hn, &bn);
        assert_eq!(a.decode_sensor(spoof.encode_sensor(&f).bytes()), Err(FrameError::Auth));
        assert_eq!(a.decode_sensor(&f.encode()), Err(FrameError::Length), "a v1 frame");
        let mut next = Link::v2(&key);
        next.start_session(&hn, &bn2); // the next session: same host nonce even
        assert_eq!(next.decode_sensor(good.bytes()), Err(FrameError::Auth), "replay from an old session");
        for i in 0..good.bytes().len() * 8 {
            let mut m = good.bytes().to_vec();
            m[i / 8] ^= 1 << (i % 8);
            assert!(a.decode_sensor(&m).is_err(), "bit {i}");
        }
        let ack = a.encode_hello_ack(&f, &hn, &bn);
        assert_eq!(a.decode_hello_ack(ack.bytes(), &hn), Ok((f, bn)));
        assert_eq!(a.decode_hello_ack(ack.bytes(), &[9u8; 16]), Err(FrameError::Auth), "an answer to an older HELLO");
        let fresh = Link::v2(&key);
        assert_eq!(fresh.decode_sensor(good.bytes()), Err(FrameError::Auth), "no session yet");
    }

    /// The udp backend on v2 against a scripted bridge: the handshake starts
    /// a session; then v1 frames with a valid CRC, frames under another key
    /// and frames of another session from the bridge's own address are
    /// dropped as unauthenticated and never become a reading.
    #[test]
    fn v2_backend_accepts_only_its_session() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let kp = dir.path().join("k");
        std::fs::write(&kp, "0f".repeat(32)).unwrap();
        std::fs::set_permissions(&kp, std::fs::Permissions::from_mode(0o600)).unwrap();
        let key = Key::load(&kp).unwrap();
        let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
        bridge.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let mut b = UdpBackend::new(UdpConfig {
            bind: "127.0.0.1:0".into(),
            bridge: bridge.local_addr().unwrap().to_string(),
            handshake_timeout: 2.0,
            key_file: kp.display().to_string(),
            ..Default::default()
        });
        b.configure(1e-3).unwrap();
        assert_eq!(b.version(), 2);
        let k2 = key.clone();
        let t = std::thread::spawn(move || {
            let mut link = Link::v2(&k2);
            let mut buf = [0u8; 128];
            let (n, host) = bridge.recv_from(&mut buf).unwrap();
            let (seq, hn) = link.decode_hello(&buf[..n]).unwrap();
            let bn = [0x42u8; 16];
            let f = |seq: u32, echo_seq: u32, h: f32| SensorFrame { seq, echo_seq, h_m: h, ..Default::default() };
            bridge.send_to(link.encode_hello_ack(&f(1, seq, 0.016), &hn, &bn).bytes(), host).unwrap();
            link.start_session(&hn, &bn);
            // Forgeries, then one genuine frame.
            bridge.send_to(&f(2, seq, 0.030).encode(), host).unwrap();
            let mut other = Link::v2(&Key::from_bytes(&[1u8; 32]).unwrap());
            other.start_session(&hn, &bn);
            bridge.send_to(other.encode_sensor(&f(3, seq, 0.030)).bytes(), host).unwrap();
            let mut old = Link::v2(&k2);
            old.start_session(&hn, &[0x41u8; 16]);
            bridge.send_to(old.encode_sensor(&f(4, seq, 0.030)).bytes(), host).unwrap();
            bridge.send_to(link.encode_sensor(&f(5, seq, 0.017)).bytes(), host).unwrap();
        });
        b.activate().unwrap();
        t.join().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let mut earlier = Vec::new();
        let r = b.read_each(0.0, &mut |e| earlier.push(*e)).unwrap();
        // The HELLO answer (pending) and the genuine frame; nothing forged.
        assert_eq!(earlier.len(), 1);
        assert_eq!(earlier[0].sensors.h_m, 0.016f32 as f64);
        assert_eq!(r.sensors.h_m, 0.017f32 as f64);
        let s = b.stats();
        assert_eq!((s.frames_ok, s.dropped_auth, s.dropped_malformed), (2, 2, 1), "{s:?}");
    }

    mod prop {
        use super::*;
        use proptest::prelude::*;

        fn links() -> (Link, Link) {
            let key = Key::from_bytes(&[0x33u8; 32]).unwrap();
            let mut l = Link::v2(&key);
            l.start_session(&[1u8; 16], &[2u8; 16]);
            (Link::V1, l)
        }

        proptest! {
            #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

            /// Any bytes: no decoder of either version panics.
            #[test]
            fn decoders_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..120)) {
                let (v1, v2) = links();
                for l in [&v1, &v2] {
                    let _ = l.decode_sensor(&bytes);
                    let _ = l.decode_command(&bytes);
                    let _ = l.decode_hello(&bytes);
                    let _ = l.decode_hello_ack(&bytes, &[1u8; 16]);
                }
            }

            /// Any frame round-trips bit for bit (NaN payloads included),
            /// and any change of its bytes is refused by v2.
            #[test]
            fn v2_round_trip_and_every_mutation_refused(
                seq in any::<u32>(), ts in any::<u64>(), echo in any::<u32>(), st in any::<u16>(),
                v in proptest::array::uniform4(any::<u32>()), flip in 0usize..(SENSOR_LEN_V2 * 8), cut in 0usize..SENSOR_LEN_V2
            ) {
                let (_, l) = links();
                let f = SensorFrame { seq, timestamp_us: ts, echo_seq: echo, status: st,
                    p_aw_pa: f32::from_bits(v[0]), p_bel_pa: f32::from_bits(v[1]), flow_m3ps: f32::from_bits(v[2]), h_m: f32::from_bits(v[3]) };
                let w = l.encode_sensor(&f);
                let g = l.decode_sensor(w.bytes()).unwrap();
                prop_assert_eq!((g.seq, g.timestamp_us, g.echo_seq, g.status), (seq, ts, echo, st));
                prop_assert_eq!([g.p_aw_pa.to_bits(), g.p_bel_pa.to_bits(), g.flow_m3ps.to_bits(), g.h_m.to_bits()], v);
                let mut m = w.bytes().to_vec();
                m[flip / 8] ^= 1 << (flip % 8);
                prop_assert!(l.decode_sensor(&m).is_err());
                prop_assert!(l.decode_sensor(&w.bytes()[..cut]).is_err());
            }
        }
    }
}
