//! A fake A1 motion controller on 127.0.0.1, for tests and benchmarks: it speaks the robot's side
//! of the protocol, answering each valid 610-byte command with one 771-byte state, checks every
//! command's length and CRC, and records what it received.
//!
//! It binds only the loopback address (an ephemeral port) and never sends anywhere but back to the
//! sender of a command. Knobs (atomics, changeable while it runs): stay silent, corrupt the CRC of
//! every n-th reply, send a short datagram every n-th reply, press remote keys, report a power draw,
//! shift the tick (an MCU tick reset) or send one tick far ahead.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU16, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use robot::wire::MODE_SERVO;
use robot::{NUM_MOTORS, STAND_POSE};

use crate::safety::{classify, CommandKind};
use crate::wire::remote::WirelessRemote;
use crate::wire::{DecodeError, LowCmdDatagram, LowStateDatagram, WireMotorCmd};

/// One command as the fake robot received it.
#[derive(Debug, Clone, Copy)]
pub struct CommandRecord {
    /// Arrival time.
    pub at: Instant,
    /// What it asks of the joints.
    pub kind: CommandKind,
    /// The 12 joint commands.
    pub motors: [WireMotorCmd; NUM_MOTORS],
    /// Whether a state reply was sent for it (`None`: silent), and which kind.
    pub reply: Reply,
}

/// What the fake robot answered to one command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// Nothing.
    Silent,
    /// A valid state.
    Valid,
    /// A 771-byte state with a wrong CRC.
    BadCrc,
    /// A truncated state.
    Short,
}

/// Counters of the fake robot.
#[derive(Debug, Default)]
pub struct FakeCounters {
    /// Datagrams received.
    pub received: AtomicU64,
    /// Received with a length other than 610.
    pub bad_length: AtomicU64,
    /// Received with a CRC mismatch.
    pub bad_crc: AtomicU64,
    /// Valid states sent.
    pub sent_valid: AtomicU64,
    /// Bad-CRC states sent.
    pub sent_bad_crc: AtomicU64,
    /// Short datagrams sent.
    pub sent_short: AtomicU64,
}

/// Shared settings and records.
#[derive(Debug, Default)]
pub struct FakeShared {
    stop: AtomicBool,
    /// Answer commands (false: stay silent).
    pub answering: AtomicBool,
    /// Every n-th reply gets a wrong CRC (0: never).
    pub bad_crc_every: AtomicU32,
    /// Every n-th reply is cut to 700 bytes (0: never).
    pub short_every: AtomicU32,
    /// Remote keys reported in each state.
    pub remote_keys: AtomicU16,
    /// Reported tauEst (raw counts, 1/256 N·m) and dq (mrad/s) of every joint, for power tests.
    pub tau_est_counts: AtomicU32,
    /// See [`Self::tau_est_counts`].
    pub dq_mrad_s: AtomicU32,
    /// Added (wrapping) to every tick from now on: a value that moves the tick back by more than
    /// it has advanced models an MCU tick reset.
    pub tick_offset: AtomicU32,
    /// Added to the next reply's tick only, then cleared: one valid datagram with a tick far ahead.
    pub tick_jump_once: AtomicU32,
    /// Counters.
    pub counters: FakeCounters,
    /// Every command received, in order.
    pub log: Mutex<Vec<CommandRecord>>,
}

/// A running fake robot.
pub struct FakeRobot {
    addr: SocketAddr,
    shared: Arc<FakeShared>,
    thread: Option<JoinHandle<()>>,
}

impl FakeRobot {
    /// Start on 127.0.0.1 (ephemeral port). The first state carries tick `start_tick` µs (choose a
    /// value just below 2³² to exercise the wrap); later ticks advance with real time.
    pub fn start(start_tick: u32, answering: bool) -> std::io::Result<Self> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        socket.set_read_timeout(Some(Duration::from_millis(5)))?;
        let addr = socket.local_addr()?;
        let shared = Arc::new(FakeShared { answering: AtomicBool::new(answering), ..Default::default() });
        shared.log.lock().map(|mut l| l.reserve(1 << 16)).ok();
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new().name("fake-robot".into()).spawn(move || serve(socket, s, start_tick))?;
        Ok(Self { addr, shared, thread: Some(thread) })
    }

    /// The address to give the hal as `robot-addr`.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Settings and records.
    pub fn shared(&self) -> &FakeShared {
        &self.shared
    }

    /// A copy of the command log.
    pub fn log(&self) -> Vec<CommandRecord> {
        self.shared.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Stop the thread.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for FakeRobot {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn serve(socket: UdpSocket, s: Arc<FakeShared>, start_tick: u32) {
    // The robot clock starts with the first reply, so `start_tick` is the first state's tick.
    let mut t0: Option<Instant> = None;
    let mut rx = [0u8; 2048];
    let mut last_tick: Option<u32> = None;
    let mut replies: u64 = 0;
    let mut state = LowStateDatagram::default();
    state.imu.quaternion_wxyz = [1.0, 0.0, 0.0, 0.0];
    state.imu.accelerometer = [0.0, 0.0, 9.81];
    for (i, m) in state.motors[..NUM_MOTORS].iter_mut().enumerate() {
        m.mode = MODE_SERVO;
        m.q = STAND_POSE[i] as f32;
        m.temperature = 30;
    }
    state.foot_force = [120, 118, 125, 121];
    while !s.stop.load(Ordering::SeqCst) {
        let (n, from) = match socket.recv_from(&mut rx) {
            Ok(x) => x,
            Err(_) => continue, // timeout: check the stop flag
        };
        let at = Instant::now();
        s.counters.received.fetch_add(1, Ordering::Relaxed);
        let cmd = match LowCmdDatagram::decode(&rx[..n]) {
            Ok(c) => c,
            Err(DecodeError::Length { .. }) => {
                s.counters.bad_length.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            Err(DecodeError::Crc { .. }) => {
                s.counters.bad_crc.fetch_add(1, Ordering::Relaxed);
                continue;
            }
        };
        let mut reply = Reply::Silent;
        if s.answering.load(Ordering::SeqCst) {
            replies += 1;
            // A strictly increasing µs tick from real time, wrapping at 2^32.
            let elapsed = t0.get_or_insert(at).elapsed();
            let mut tick = start_tick.wrapping_add(elapsed.as_micros() as u32);
            if let Some(last) = last_tick {
                if (tick.wrapping_sub(last) as i32) <= 0 {
                    tick = last.wrapping_add(1);
                }
            }
            last_tick = Some(tick);
            let once = s.tick_jump_once.swap(0, Ordering::SeqCst);
            state.tick = tick.wrapping_add(s.tick_offset.load(Ordering::SeqCst)).wrapping_add(once);
            let tau = s.tau_est_counts.load(Ordering::Relaxed) as i16;
            let dq = s.dq_mrad_s.load(Ordering::Relaxed) as f32 / 1000.0;
            for m in &mut state.motors[..NUM_MOTORS] {
                m.tau_est = tau;
                m.dq = dq;
            }
            WirelessRemote { keys: s.remote_keys.load(Ordering::Relaxed), ..Default::default() }.write(&mut state.wireless_remote);
            let mut bytes = state.to_bytes();
            let every = |a: &AtomicU32| {
                let k = a.load(Ordering::Relaxed) as u64;
                k != 0 && replies.is_multiple_of(k)
            };
            let len = if every(&s.bad_crc_every) {
                // Poison a joint value too: a hal that ignored the CRC would publish it.
                bytes[LowStateDatagram::MOTORS_OFFSET + 1..LowStateDatagram::MOTORS_OFFSET + 5].copy_from_slice(&99.0f32.to_le_bytes());
                bytes[LowStateDatagram::CRC_OFFSET] ^= 0x5A;
                reply = Reply::BadCrc;
                s.counters.sent_bad_crc.fetch_add(1, Ordering::Relaxed);
                LowStateDatagram::LEN
            } else if every(&s.short_every) {
                reply = Reply::Short;
                s.counters.sent_short.fetch_add(1, Ordering::Relaxed);
                700
            } else {
                reply = Reply::Valid;
                s.counters.sent_valid.fetch_add(1, Ordering::Relaxed);
                LowStateDatagram::LEN
            };
            let _ = socket.send_to(&bytes[..len], from);
        }
        let rec = CommandRecord { at, kind: classify(&cmd), motors: core::array::from_fn(|i| cmd.motors[i]), reply };
        if let Ok(mut log) = s.log.lock() {
            log.push(rec);
        }
    }
}
