//! dfav-linkem: the link between two network namespaces, in userspace, with a delay, a jitter
//! and a loss rate: what `tc netem` does on a veth pair, for kernels built without the netem
//! qdisc (CONFIG_NET_SCH_NETEM). scripts/netns.sh starts it (`up NAME --link emulated`) and
//! restarts it with new figures (`netem NAME ...`); docs/remote.md, "Between two network
//! namespaces".
//!
//! ```text
//! dfav-linkem --a NS_A --b NS_B [--dev dfav0] [--delay-us D] [--jitter-us J] [--loss PCT] [--seed S]
//! ```
//!
//! Each namespace has a persistent TUN device `--dev` (made by the script, with its address).
//! This process enters namespace a (setns on /run/netns/NS_A), opens /dev/net/tun there and
//! attaches to a's device, then does the same in b: a TUN file belongs to the namespace it was
//! opened in, so one process holds both ends. It then carries every IP packet one side sends
//! to the other side: it holds the packet for D ± J µs (uniform, drawn per packet) from the
//! moment it read it, and drops it with probability PCT %. Packets stay in order (a packet is
//! never sent before the one read before it, so the jitter never reorders; `tc netem` with
//! jitter may). Each direction gets the same figures, so a round trip takes at least
//! 2 × (D − J) plus this process's own cost: a packet is never sent before its time. One thread
//! waits on both devices with `ppoll` and a timeout of the next packet's time, at a timer slack
//! of 1 ns.
//!
//! Exit status: 2 for a bad command line, 1 when a namespace or device cannot be opened or a
//! device fails; it runs until killed otherwise.

#![deny(unsafe_code)]

use nix::poll::{ppoll, PollFd, PollFlags};
use nix::sched::{setns, CloneFlags};
use nix::sys::time::TimeSpec;
use std::collections::VecDeque;
use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::AsFd;
use std::os::unix::fs::OpenOptionsExt;
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime};

const USAGE: &str = "usage: dfav-linkem --a NS_A --b NS_B [--dev dfav0] [--delay-us D] [--jitter-us J] [--loss PCT] [--seed S]";
/// At most this many packets in flight per direction (then the newest is dropped).
const QUEUE_LIMIT: usize = 10_000;

fn main() -> ExitCode {
    let args = match Args::parse(std::env::args().skip(1)) {
        Ok(args) => args,
        Err(why) => {
            eprintln!("dfav-linkem: {why}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let mut link = match Link::open(&args) {
        Ok(link) => link,
        Err(e) => {
            eprintln!("dfav-linkem: {e}");
            return ExitCode::from(1);
        }
    };
    eprintln!("dfav-linkem: {args}");
    loop {
        if let Err(e) = link.carry() {
            eprintln!("dfav-linkem: {e}");
            return ExitCode::from(1);
        }
    }
}

/// What stops the link.
#[derive(Debug)]
enum Error {
    /// /run/netns/NS cannot be opened or entered.
    Namespace { ns: String, source: io::Error },
    /// The TUN device cannot be opened or attached to.
    Attach {
        ns: String,
        dev: String,
        source: io::Error,
    },
    /// The timer slack cannot be set.
    TimerSlack(io::Error),
    /// Waiting on the devices failed.
    Poll(io::Error),
    /// A device reported an error or went away (its namespace was removed).
    DeviceGone { side: Side },
    /// Reading a device failed.
    Read { side: Side, source: io::Error },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Namespace { ns, source } => {
                write!(f, "namespace {ns} (/run/netns/{ns}): {source}")
            }
            Error::Attach { ns, dev, source } => {
                write!(f, "TUN device {dev} in namespace {ns}: {source}")
            }
            Error::TimerSlack(e) => write!(f, "prctl(PR_SET_TIMERSLACK): {e}"),
            Error::Poll(e) => write!(f, "ppoll: {e}"),
            Error::DeviceGone { side } => write!(f, "the device of side {side} is gone"),
            Error::Read { side, source } => write!(f, "read from side {side}: {source}"),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Side {
    A,
    B,
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Side::A => "a",
            Side::B => "b",
        })
    }
}

/// The command line.
struct Args {
    a: String,
    b: String,
    dev: String,
    delay: Duration,
    jitter: Duration,
    /// Per packet, in [0, 1].
    loss: f64,
    seed: u64,
}

impl Args {
    fn parse(mut it: impl Iterator<Item = String>) -> Result<Args, String> {
        let mut args = Args {
            a: String::new(),
            b: String::new(),
            dev: "dfav0".into(),
            delay: Duration::ZERO,
            jitter: Duration::ZERO,
            loss: 0.0,
            seed: SystemTime::now()
                .duration_since(SystemTime::UNIX_EPOCH)
                .map_or(0x9e37_79b9, |d| d.as_nanos() as u64),
        };
        while let Some(flag) = it.next() {
            let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
            match flag.as_str() {
                "--a" => args.a = value,
                "--b" => args.b = value,
                "--dev" => args.dev = value,
                "--delay-us" => args.delay = micros(&flag, &value)?,
                "--jitter-us" => args.jitter = micros(&flag, &value)?,
                "--loss" => {
                    args.loss = value
                        .trim_end_matches('%')
                        .parse::<f64>()
                        .ok()
                        .filter(|l| (0.0..=100.0).contains(l))
                        .ok_or_else(|| format!("--loss: a percentage in 0..100, not {value}"))?
                        / 100.0
                }
                "--seed" => {
                    args.seed = value
                        .parse()
                        .map_err(|_| format!("--seed: not an integer: {value}"))?
                }
                _ => return Err(format!("unknown flag {flag}")),
            }
        }
        if args.a.is_empty() || args.b.is_empty() {
            return Err("--a and --b are required".into());
        }
        if args.a == args.b {
            return Err("--a and --b must be two namespaces".into());
        }
        if args.dev.is_empty() || args.dev.len() >= libc::IFNAMSIZ || args.dev.contains('\0') {
            return Err(format!("--dev: 1 to {} bytes", libc::IFNAMSIZ - 1));
        }
        Ok(args)
    }
}

impl fmt::Display for Args {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{a}/{dev} <-> {b}/{dev}: delay {d} µs, jitter {j} µs, loss {l} % each way",
            a = self.a,
            b = self.b,
            dev = self.dev,
            d = self.delay.as_secs_f64() * 1e6,
            j = self.jitter.as_secs_f64() * 1e6,
            l = self.loss * 100.0
        )
    }
}

/// A duration given in (fractional) microseconds.
fn micros(flag: &str, value: &str) -> Result<Duration, String> {
    value
        .parse::<f64>()
        .ok()
        .filter(|us| us.is_finite() && *us >= 0.0 && *us < 1e9)
        .map(|us| Duration::from_nanos((us * 1000.0).round() as u64))
        .ok_or_else(|| format!("{flag}: a duration in µs (0 to 1e9), not {value}"))
}

/// The TUN device `dev` of the network namespace `ns`, non-blocking. Leaves this thread in `ns`.
fn open_tun(ns: &str, dev: &str) -> Result<File, Error> {
    let enter = || -> io::Result<()> {
        let handle = File::open(format!("/run/netns/{ns}"))?;
        Ok(setns(handle.as_fd(), CloneFlags::CLONE_NEWNET)?)
    };
    enter().map_err(|source| Error::Namespace {
        ns: ns.into(),
        source,
    })?;
    let attach = || -> io::Result<File> {
        let tun = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open("/dev/net/tun")?;
        tun_set_iff(&tun, dev)?;
        Ok(tun)
    };
    attach().map_err(|source| Error::Attach {
        ns: ns.into(),
        dev: dev.into(),
        source,
    })
}

/// struct ifreq as TUNSETIFF reads it: the name, then the flags (the rest of the union unused).
#[repr(C)]
struct IfReq {
    name: [libc::c_char; libc::IFNAMSIZ],
    flags: libc::c_short,
    _pad: [u8; 22],
}

/// Attach `tun` (an open /dev/net/tun) to the TUN device `dev` of its namespace: IFF_TUN (IP
/// packets), IFF_NO_PI (no packet-information header), as `ip tuntap add mode tun` made it.
#[allow(unsafe_code)]
fn tun_set_iff(tun: &File, dev: &str) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    /// _IOW('T', 202, int).
    const TUNSETIFF: libc::c_ulong = 0x4004_54ca;
    let mut ifr = IfReq {
        name: [0; libc::IFNAMSIZ],
        flags: (libc::IFF_TUN | libc::IFF_NO_PI) as libc::c_short,
        _pad: [0; 22],
    };
    // `dev` is shorter than IFNAMSIZ (Args::parse), so the name stays NUL-terminated.
    for (d, s) in ifr.name.iter_mut().zip(dev.bytes()) {
        *d = s as libc::c_char;
    }
    // SAFETY: `tun` is an open file for the duration of the call; `ifr` is a valid, initialised
    // struct of at least the size of the kernel's struct ifreq (40 bytes on Linux), which
    // TUNSETIFF reads and writes back, and which outlives the call.
    let r = unsafe { libc::ioctl(tun.as_raw_fd(), TUNSETIFF as _, &mut ifr as *mut IfReq) };
    if r < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// xorshift64*: the per-packet draws (jitter, loss); no need for more.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed | 1)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One direction of the link: the packets read from one side, sent to the other when due.
struct Queue {
    packets: VecDeque<(Instant, Vec<u8>)>,
    last_due: Option<Instant>,
}

/// Both devices and both directions.
struct Link {
    tun: [File; 2],
    /// queue[i]: read from tun[i], sent to tun[1 - i].
    queue: [Queue; 2],
    delay: Duration,
    jitter: Duration,
    loss: f64,
    rng: Rng,
    buf: Vec<u8>,
}

impl Link {
    fn open(args: &Args) -> Result<Link, Error> {
        let a = open_tun(&args.a, &args.dev)?;
        let b = open_tun(&args.b, &args.dev)?;
        nix::sys::prctl::set_timerslack(1).map_err(|e| Error::TimerSlack(e.into()))?;
        let queue = || Queue {
            packets: VecDeque::new(),
            last_due: None,
        };
        Ok(Link {
            tun: [a, b],
            queue: [queue(), queue()],
            delay: args.delay,
            jitter: args.jitter,
            loss: args.loss,
            rng: Rng::new(args.seed),
            buf: vec![0; 65536],
        })
    }

    /// Send what is due, wait for a packet or the next due time, read what came.
    fn carry(&mut self) -> Result<(), Error> {
        let next = (0..2).filter_map(|i| self.send_due(i)).min();
        let timeout = next.map(|due| TimeSpec::from(due.saturating_duration_since(Instant::now())));
        let [a, b] = &self.tun;
        let mut fds = [
            PollFd::new(a.as_fd(), PollFlags::POLLIN),
            PollFd::new(b.as_fd(), PollFlags::POLLIN),
        ];
        match ppoll(&mut fds, timeout, None) {
            Ok(_) => {}
            Err(nix::errno::Errno::EINTR) => return Ok(()),
            Err(e) => return Err(Error::Poll(e.into())),
        }
        let ready = fds.map(|p| p.revents().unwrap_or(PollFlags::empty()));
        for (i, side) in [Side::A, Side::B].into_iter().enumerate() {
            if ready[i].intersects(PollFlags::POLLERR | PollFlags::POLLHUP | PollFlags::POLLNVAL) {
                return Err(Error::DeviceGone { side });
            }
            if ready[i].contains(PollFlags::POLLIN) {
                self.read_all(i)
                    .map_err(|source| Error::Read { side, source })?;
            }
        }
        Ok(())
    }

    /// Read every packet waiting on tun[i]; queue the ones not lost.
    fn read_all(&mut self, i: usize) -> io::Result<()> {
        loop {
            let n = match self.tun[i].read(&mut self.buf) {
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            let now = Instant::now();
            if self.loss > 0.0 && self.rng.unit() < self.loss {
                continue;
            }
            let delay = if self.jitter.is_zero() {
                self.delay
            } else {
                let j = (self.rng.unit() * 2.0 - 1.0) * self.jitter.as_secs_f64();
                Duration::from_secs_f64((self.delay.as_secs_f64() + j).max(0.0))
            };
            let q = &mut self.queue[i];
            // Never before the packet read before it: the jitter does not reorder.
            let due = q
                .last_due
                .map_or(now + delay, |last| (now + delay).max(last));
            q.last_due = Some(due);
            if q.packets.len() < QUEUE_LIMIT {
                q.packets.push_back((due, self.buf[..n].to_vec()));
            }
        }
    }

    /// Write the packets of queue[i] that are due to the other side; the time of the next one.
    fn send_due(&mut self, i: usize) -> Option<Instant> {
        let now = Instant::now();
        let q = &mut self.queue[i];
        while let Some((due, _)) = q.packets.front() {
            if *due > now {
                return Some(*due);
            }
            if let Some((_, p)) = q.packets.pop_front() {
                // A write a device refuses (its queue full, the interface going down) drops
                // the packet, as a full qdisc would; TCP above retransmits.
                let _ = self.tun[1 - i].write(&p);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Args, String> {
        Args::parse(s.split_whitespace().map(String::from))
    }

    #[test]
    fn the_command_line() {
        let a = parse("--a x --b y --delay-us 250 --jitter-us 0.5 --loss 1% --seed 7").unwrap();
        assert_eq!(
            (a.a.as_str(), a.b.as_str(), a.dev.as_str()),
            ("x", "y", "dfav0")
        );
        assert_eq!(a.delay, Duration::from_micros(250));
        assert_eq!(a.jitter, Duration::from_nanos(500));
        assert!((a.loss - 0.01).abs() < 1e-12);
        assert_eq!(a.seed, 7);
        for bad in [
            "--a x",
            "--a x --b x",
            "--a x --b y --delay-us -1",
            "--a x --b y --loss 101",
            "--a x --b y --dev 0123456789abcdef",
            "--a x --b y --frob 1",
            "--a x --b",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn draws_are_uniform_in_the_unit_interval() {
        let mut r = Rng::new(1);
        let n = 100_000;
        let mean = (0..n)
            .map(|_| r.unit())
            .inspect(|u| assert!((0.0..1.0).contains(u)))
            .sum::<f64>()
            / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
    }
}
