//! `testlung bridge-sim`: a separate process that plays the I/O bridge of
//! the UDP protocol (`docs/udp-protocol.md`) with the core's virtual rig,
//! so the `udp` backend can be tested end to end on one machine.
//!
//! The rig is the core's [`SimulatedRig`] (the same as `simulate` and the
//! `sim` backend), starting where they start (`sim.h_start`, else the first
//! set-point). Per valid command frame it steps the rig one step with the
//! duty its output stage holds — the command's duty when ENABLE, else 0;
//! nothing after SAFE_STOP until the next HELLO — and answers with a sensor
//! frame; a HELLO is answered without stepping. Commands from any address
//! other than the one that sent the first HELLO are dropped and counted, as
//! are bad frames. **Watchdog**: when no command arrived for
//! `--watchdog-ms`, the output stage drops to PWM 0 with the enable off and
//! the WATCHDOG status bit is set; from then on the rig is no longer paced
//! by commands but runs in real time (one step per 1/rate of wall time) with
//! the output off, as a real plate would, until the next valid command. Faults can be injected: random frame drops,
//! a reply delay, corrupted frames (one bit flipped after the CRC), a stuck
//! or NaN sensor channel from a given time on, a height excursion, and a
//! run of lost frames; from `--fault-at` on also a hang (`--stall-ms`, its
//! watchdog fires), an emergency stop (`--e-stop`: SAFE), `--sensor-fault`,
//! an output stage that drops out (`--output-off`: ENABLED clear), and one
//! glitch frame delivered together with the next (`--glitch-h-mm`). Times
//! are rig time (steps × 1/rate).
//!
//! Protocol v2 with `--key-file` (HELLO nonces seen recently are refused as
//! replays; a command `seq` must advance by 1 … [`COMMAND_WINDOW`]), v1 only
//! with `--insecure`.
//!
//! On exit (SIGINT/SIGTERM) it prints one summary line to stdout:
//! `bridge-sim: last command seq=… duty=… enable=… safe=…; commands …`.

use std::collections::VecDeque;
use std::io::Write;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use testlung::params::Params;
use testlung::closed_loop::start_height;
use testlung::sim_rig::SimulatedRig;

use super::backend::status;
use super::supervisor::Channel;
use super::auth::{self, Key, NONCE_LEN};
use super::udp::{flags, seq_in_window, CommandFrame, Link, SensorFrame, Wire};

/// Largest forward jump of the command sequence the bridge accepts (a
/// command can be lost, but 65 536 in a row is 65 s at 1 kHz: a forged jump).
pub const COMMAND_WINDOW: u32 = 1 << 16;
/// HELLO nonces remembered, so a replayed HELLO is refused.
const NONCE_CACHE: usize = 16;

/// `testlung bridge-sim`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeSimArgs {
    /// Address to listen on, e.g. 127.0.0.1:5005 (port 0 = any; the chosen
    /// address is printed on the first line of stdout).
    #[arg(long)]
    pub listen: String,
    /// Configuration file for the rig (core sections; `[runtime]` ignored).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Step rate, Hz (must equal the runtime's `--rate`).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1000.0)]
    pub rate: f64,
    /// Probability of not answering a command (0 … 1).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub drop: f64,
    /// Delay of every answer, ms.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Probability of corrupting an answer (one bit flipped after the CRC).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub corrupt: f64,
    /// Channel (p_aw, p_bel, flow, h) that sticks at its value from `--fault-at` on.
    #[arg(long)]
    pub stuck: Option<String>,
    /// Channel that reads NaN from `--fault-at` on.
    #[arg(long)]
    pub nan: Option<String>,
    /// The height reading jumps to this value (mm) from `--fault-at` on.
    #[arg(long, allow_negative_numbers = true)]
    pub height_excursion_mm: Option<f64>,
    /// Number of answers lost in a row from `--fault-at` on.
    #[arg(long, default_value_t = 0)]
    pub lose_frames: u64,
    /// Rig time (s) at which the stuck/NaN/excursion/lost-frame fault starts.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub fault_at: f64,
    /// Output to zero when no command arrived for this long, ms (0 = off).
    #[arg(long, allow_negative_numbers = true, default_value_t = 100.0)]
    pub watchdog_ms: f64,
    /// Seed of the fault injection.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The pre-shared key of protocol v2 (hex text, file mode 0600).
    #[arg(long)]
    pub key_file: Option<PathBuf>,
    /// Speak protocol v1 (CRC only, no authentication) instead of v2.
    #[arg(long)]
    pub insecure: bool,
    /// At `--fault-at` the bridge stops serving for this long, ms (its
    /// watchdog fires when longer than `--watchdog-ms`).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub stall_ms: f64,
    /// At `--fault-at` the bridge goes to its safe state on its own (an
    /// emergency-stop button): status SAFE, output off.
    #[arg(long)]
    pub e_stop: bool,
    /// From `--fault-at` on the bridge reports SENSOR_FAULT (values unchanged).
    #[arg(long)]
    pub sensor_fault: bool,
    /// From `--fault-at` on the output stage stays off (status ENABLED clear,
    /// PWM 0) whatever the host commands.
    #[arg(long)]
    pub output_off: bool,
    /// At `--fault-at` one answer reports this height (mm) and is held back
    /// and sent right before the next answer (network jitter: two frames
    /// arrive in one cycle, the glitch first).
    #[arg(long, allow_negative_numbers = true)]
    pub glitch_h_mm: Option<f64>,
}

struct Faults {
    stuck: Option<Channel>,
    nan: Option<Channel>,
    stuck_value: Option<f64>,
}

fn channel(name: &Option<String>, what: &str) -> Result<Option<Channel>> {
    match name {
        None => Ok(None),
        Some(s) => Channel::parse(s).map(Some).ok_or_else(|| anyhow!("--{what} {s:?}: expected one of p_aw, p_bel, flow, h")),
    }
}

fn set(s: &mut testlung::plant::Sensors, c: Channel, v: f64) {
    match c {
        Channel::PAw => s.p_aw_pa = v,
        Channel::PBel => s.p_bel_pa = v,
        Channel::Flow => s.flow_m3ps = v,
        Channel::H => s.h_m = v,
    }
}

/// Run the bridge until SIGINT/SIGTERM.
pub fn bridge_sim(a: &BridgeSimArgs) -> Result<()> {
    if !(a.rate.is_finite() && a.rate >= 1.0 && a.rate <= super::MAX_RATE_HZ) {
        bail!("--rate {} Hz is out of range: allowed 1 … {} Hz", testlung::units::fmt_edge(a.rate), super::MAX_RATE_HZ);
    }
    for (v, n) in [(a.drop, "drop"), (a.corrupt, "corrupt")] {
        if !(0.0..=1.0).contains(&v) {
            bail!("--{n} {v} must be a probability in [0, 1]");
        }
    }
    // Every number bounded before anything is bound or stepped: a NaN must
    // not switch the watchdog or a fault off, a huge value must not panic in
    // a Duration conversion.
    for (v, name, lo, hi, unit) in [
        (a.delay_ms, "delay-ms", 0.0, 10_000.0, "ms"),
        (a.stall_ms, "stall-ms", 0.0, 60_000.0, "ms"),
        (a.glitch_h_mm.unwrap_or(0.0), "glitch-h-mm", -1000.0, 1000.0, "mm"),
        (a.watchdog_ms, "watchdog-ms", 0.0, 10_000.0, "ms (0 = off)"),
        (a.fault_at, "fault-at", 0.0, 7.0 * 86_400.0, "s"),
    ] {
        if !(v >= lo && v <= hi) {
            bail!("--{name} {v} is out of range: allowed {lo} … {hi} {unit}");
        }
    }
    if let Some(h) = a.height_excursion_mm {
        if !(h.is_finite() && (-100.0..=200.0).contains(&h)) {
            bail!("--height-excursion-mm {h} is out of range: allowed -100 … 200 mm");
        }
    }
    let params = match &a.config {
        Some(p) => super::load_config(p)?.0,
        None => Params::default(),
    };
    let ts = 1.0 / a.rate;
    let h_ref0 = params.reference.h_schedule.first().map(|p| p.1).unwrap_or(params.rig.virtual_rest);
    let h0 = start_height(&params, h_ref0);
    let mut rig = SimulatedRig::new(params.rig, ts, h0).map_err(|e| anyhow!("rig: {e}"))?;
    let p_aw = params.sim.p_aw;
    let mut faults = Faults { stuck: channel(&a.stuck, "stuck")?, nan: channel(&a.nan, "nan")?, stuck_value: None };

    let mut link = match (&a.key_file, a.insecure) {
        (Some(_), true) => bail!("--key-file (protocol v2) and --insecure (protocol v1) exclude each other"),
        (None, false) => bail!("--key-file: protocol v2 needs the pre-shared key file (hex, mode 0600); --insecure selects the unauthenticated v1"),
        (None, true) => Link::V1,
        (Some(p), false) => Link::v2(&Key::load(p).map_err(|e| anyhow!("--key-file: {e}"))?),
    };
    let sock = UdpSocket::bind(&a.listen).with_context(|| format!("--listen {}", a.listen))?;
    sock.set_read_timeout(Some(Duration::from_millis(1))).context("socket timeout")?;
    let local = sock.local_addr().context("local address")?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "bridge-sim listening on {local}")?;
        out.flush()?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context("signal handler")?;
    }

    let mut rng = a.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let t0 = Instant::now();
    let mut host: Option<SocketAddr> = None;
    let mut seq_out: u32 = 0;
    let mut last_cmd_seq: Option<u32> = None;
    let mut last_cmd = CommandFrame::default();
    let mut safe = false;
    let mut last_rx = Instant::now();
    let mut watchdog_fired = false;
    // Wall time of the next free-running step after the watchdog fired.
    let mut next_free_step = Instant::now();
    let step_dur = Duration::from_secs_f64(ts); // ts = 1/rate, rate checked above
    let mut n_watchdog = 0u64;
    let mut k: u64 = 0;
    let mut lost_left = a.lose_frames;
    let mut queue: VecDeque<(Instant, Wire)> = VecDeque::new();
    let mut seen_nonces: VecDeque<[u8; NONCE_LEN]> = VecDeque::new();
    let (mut stalled, mut glitched) = (false, false);
    let mut held: Option<Wire> = None;
    let mut output_dead = false;
    let mut n_replay = 0u64;
    let (mut n_cmd, mut n_bad, mut n_foreign, mut n_dropped, mut n_corrupt) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut buf = [0u8; 256];

    while !stop.load(Ordering::Relaxed) {
        // Send the delayed answers that are due.
        while let Some(&(due, frame)) = queue.front() {
            if Instant::now() < due {
                break;
            }
            queue.pop_front();
            if let Some(h) = host {
                let _ = sock.send_to(frame.bytes(), h);
            }
        }
        if a.watchdog_ms > 0.0 && host.is_some() && !safe && last_rx.elapsed().as_secs_f64() * 1e3 > a.watchdog_ms && !watchdog_fired {
            watchdog_fired = true;
            n_watchdog += 1;
            next_free_step = Instant::now();
        }
        if watchdog_fired {
            // Output off, the plate moves in real time.
            while Instant::now() >= next_free_step {
                rig.apply(0.0, p_aw);
                k += 1;
                next_free_step += step_dur;
            }
        }
        let (n, src) = match sock.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => continue,
            Err(_) => continue,
        };
        // A HELLO (v1: the flag of a command; v2: its own frame under the
        // long-term key, with the host's nonce) opens a session.
        let mut hello: Option<[u8; NONCE_LEN]> = None;
        let cmd = match &link {
            Link::V1 => match CommandFrame::decode(&buf[..n]) {
                Ok(c) => {
                    if c.flags & flags::HELLO != 0 {
                        hello = Some([0; NONCE_LEN]);
                    }
                    c
                }
                Err(_) => {
                    n_bad += 1;
                    continue;
                }
            },
            Link::V2 { .. } => match link.decode_hello(&buf[..n]) {
                Ok((seq, nonce)) => {
                    if seen_nonces.contains(&nonce) {
                        n_replay += 1;
                        continue;
                    }
                    if seen_nonces.len() == NONCE_CACHE {
                        seen_nonces.pop_front();
                    }
                    seen_nonces.push_back(nonce);
                    hello = Some(nonce);
                    CommandFrame { seq, timestamp_us: 0, duty: 0.0, flags: flags::HELLO }
                }
                Err(_) => match link.decode_command(&buf[..n]) {
                    Ok(c) => c,
                    Err(_) => {
                        n_bad += 1;
                        continue;
                    }
                },
            },
        };
        let mut bridge_nonce = [0u8; NONCE_LEN];
        if let Some(host_nonce) = hello {
            if matches!(link, Link::V2 { .. }) {
                bridge_nonce = auth::nonce().context("reading /dev/urandom")?;
                link.start_session(&host_nonce, &bridge_nonce);
            }
            host = Some(src);
            safe = false;
            last_cmd_seq = Some(cmd.seq);
        } else {
            if host != Some(src) {
                n_foreign += 1;
                continue;
            }
            if let Some(l) = last_cmd_seq {
                if !seq_in_window(cmd.seq, l, COMMAND_WINDOW) {
                    n_bad += 1;
                    continue;
                }
            }
            last_cmd_seq = Some(cmd.seq);
        }
        n_cmd += 1;
        last_rx = Instant::now();
        let watchdog_was = watchdog_fired;
        watchdog_fired = false;
        last_cmd = cmd;
        let host_nonce = hello;
        let hello = hello.is_some();
        if cmd.flags & flags::SAFE_STOP != 0 {
            safe = true;
        }
        // One-shot and lasting faults from --fault-at on (rig time).
        let faulted_now = k as f64 * ts >= a.fault_at;
        let mut stall_fired = false;
        if faulted_now && !hello && a.stall_ms > 0.0 && !stalled {
            // The bridge hangs (rig paused); its watchdog, which runs on its
            // own, cuts the output when the hang outlasts it, and the answer
            // to the command served next reports it.
            stalled = true;
            std::thread::sleep(Duration::from_secs_f64(a.stall_ms * 1e-3));
            if a.watchdog_ms > 0.0 && a.stall_ms > a.watchdog_ms {
                stall_fired = true;
                n_watchdog += 1;
            }
        }
        let watchdog_was = watchdog_was || stall_fired;
        if faulted_now && !hello && a.e_stop {
            safe = true;
        }
        if faulted_now && a.output_off {
            output_dead = true;
        }
        if !hello {
            let duty = cmd.duty as f64;
            let u = if safe || output_dead || cmd.flags & flags::ENABLE == 0 || !duty.is_finite() { 0.0 } else { duty };
            rig.apply(u, p_aw);
            k += 1;
        }
        let t = k as f64 * ts;
        let mut s = rig.sense(p_aw);
        let faulted = t >= a.fault_at;
        if faulted {
            if let Some(c) = faults.stuck {
                let v = *faults.stuck_value.get_or_insert(c.of(&s));
                set(&mut s, c, v);
            }
            if let Some(c) = faults.nan {
                set(&mut s, c, f64::NAN);
            }
            if let Some(h) = a.height_excursion_mm {
                s.h_m = testlung::units::mm(h);
            }
        }
        let mut st = 0u16;
        if cmd.flags & flags::ENABLE != 0 && !safe && !output_dead {
            st |= status::ENABLED;
        }
        if faulted && a.sensor_fault {
            st |= status::SENSOR_FAULT;
        }
        if safe {
            st |= status::SAFE;
        }
        if watchdog_was {
            st |= status::WATCHDOG;
        }
        seq_out = seq_out.wrapping_add(1);
        let f = SensorFrame {
            seq: seq_out,
            timestamp_us: t0.elapsed().as_micros() as u64,
            echo_seq: cmd.seq,
            status: st,
            p_aw_pa: s.p_aw_pa as f32,
            p_bel_pa: s.p_bel_pa as f32,
            flow_m3ps: s.flow_m3ps as f32,
            h_m: s.h_m as f32,
        };
        let glitch = !hello && faulted && !glitched && a.glitch_h_mm.is_some();
        let mut wire = match host_nonce {
            Some(hn) => link.encode_hello_ack(&f, &hn, &bridge_nonce),
            None if glitch => {
                glitched = true;
                let g = SensorFrame { h_m: testlung::units::mm(a.glitch_h_mm.unwrap_or(0.0)) as f32, ..f };
                held = Some(link.encode_sensor(&g));
                continue;
            }
            None => link.encode_sensor(&f),
        };
        if !hello {
            if faulted && lost_left > 0 {
                lost_left -= 1;
                n_dropped += 1;
                continue;
            }
            if a.drop > 0.0 && uniform() < a.drop {
                n_dropped += 1;
                continue;
            }
            if a.corrupt > 0.0 && uniform() < a.corrupt {
                wire.corrupt((uniform() * 1e9) as usize);
                n_corrupt += 1;
            }
        }
        if let Some(g) = held.take() {
            let _ = sock.send_to(g.bytes(), src);
        }
        if a.delay_ms > 0.0 {
            queue.push_back((Instant::now() + Duration::from_secs_f64(a.delay_ms * 1e-3), wire));
        } else {
            let _ = sock.send_to(wire.bytes(), src);
        }
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "bridge-sim: last command seq={} duty={} enable={} safe={}; commands {n_cmd}, steps {k}, rejected {n_bad}, foreign {n_foreign}, answers dropped {n_dropped}, corrupted {n_corrupt}, watchdog {n_watchdog}, replayed hellos {n_replay}, protocol v{}",
        last_cmd.seq,
        last_cmd.duty,
        (last_cmd.flags & flags::ENABLE != 0) as u8,
        safe as u8,
        link.version()
    )?;
    out.flush()?;
    Ok(())
}
