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
//! Each namespace has a persistent TUN device `--dev` (made by the script, with its address);
//! this process attaches to both and carries every IP packet one side sends to the other side:
//! it holds the packet for D ± J µs (uniform, drawn per packet) from the moment it read it, and
//! drops it with probability PCT %. Packets stay in order (a packet is never sent before the one
//! read before it, so the jitter never reorders; `tc netem` with jitter may). Each direction gets
//! the same figures, so a round trip takes at least 2 × (D − J) plus this process's own cost: a
//! packet is never sent before its time. One thread waits on both devices with `ppoll` and a
//! timeout of the next packet's time, at a timer slack of 1 ns.

use std::collections::VecDeque;
use std::ffi::CString;
use std::io;
use std::os::fd::RawFd;

/// _IOW('T', 202, int): attach to a TUN/TAP device by name.
const TUNSETIFF: libc::c_ulong = 0x4004_54ca;
const IFF_TUN: libc::c_short = 0x0001;
const IFF_NO_PI: libc::c_short = 0x1000;
/// At most this many packets in flight per direction (then the newest is dropped).
const QUEUE_LIMIT: usize = 10_000;

#[repr(C)]
struct IfReq {
    name: [libc::c_char; libc::IFNAMSIZ],
    flags: libc::c_short,
    _pad: [u8; 22],
}

struct Args {
    a: String,
    b: String,
    dev: String,
    delay_ns: u64,
    jitter_ns: u64,
    loss: f64,
    seed: u64,
}

fn usage(why: &str) -> ! {
    eprintln!(
        "dfav-linkem: {why}\nusage: dfav-linkem --a NS_A --b NS_B [--dev dfav0] [--delay-us D] [--jitter-us J] [--loss PCT] [--seed S]"
    );
    std::process::exit(2)
}

fn parse_args() -> Args {
    let mut args = Args {
        a: String::new(),
        b: String::new(),
        dev: "dfav0".into(),
        delay_ns: 0,
        jitter_ns: 0,
        loss: 0.0,
        seed: now_ns() | 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it
            .next()
            .unwrap_or_else(|| usage(&format!("{flag} needs a value")));
        let us = |v: &str| -> u64 {
            let f: f64 = v
                .parse()
                .unwrap_or_else(|_| usage(&format!("{flag}: not a number: {v}")));
            if !(f.is_finite() && f >= 0.0) {
                usage(&format!("{flag}: not a duration in µs: {v}"));
            }
            (f * 1000.0).round() as u64
        };
        match flag.as_str() {
            "--a" => args.a = value,
            "--b" => args.b = value,
            "--dev" => args.dev = value,
            "--delay-us" => args.delay_ns = us(&value),
            "--jitter-us" => args.jitter_ns = us(&value),
            "--loss" => {
                args.loss = value
                    .trim_end_matches('%')
                    .parse()
                    .ok()
                    .filter(|l: &f64| (0.0..=100.0).contains(l))
                    .unwrap_or_else(|| usage(&format!("--loss: a percentage, not {value}")))
            }
            "--seed" => {
                args.seed = value
                    .parse::<u64>()
                    .unwrap_or_else(|_| usage(&format!("--seed: not an integer: {value}")))
                    | 1
            }
            _ => usage(&format!("unknown flag {flag}")),
        }
    }
    if args.a.is_empty() || args.b.is_empty() {
        usage("--a and --b are required");
    }
    if args.dev.is_empty() || args.dev.len() >= libc::IFNAMSIZ {
        usage("--dev: 1 to 15 bytes");
    }
    args
}

fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn check(r: libc::c_int, what: &str) -> io::Result<libc::c_int> {
    if r < 0 {
        let e = io::Error::last_os_error();
        Err(io::Error::new(e.kind(), format!("{what}: {e}")))
    } else {
        Ok(r)
    }
}

/// The TUN device `dev` of the network namespace `ns` (/run/netns/NS), non-blocking.
fn open_tun(ns: &str, dev: &str) -> io::Result<RawFd> {
    let path = CString::new(format!("/run/netns/{ns}")).unwrap();
    // SAFETY: plain system calls on a valid C string and a valid ifreq.
    unsafe {
        let nsfd = check(
            libc::open(path.as_ptr(), libc::O_RDONLY | libc::O_CLOEXEC),
            &format!("open /run/netns/{ns}"),
        )?;
        let entered = check(libc::setns(nsfd, libc::CLONE_NEWNET), &format!("setns {ns}"));
        libc::close(nsfd);
        entered?;
        let fd = check(
            libc::open(
                c"/dev/net/tun".as_ptr(),
                libc::O_RDWR | libc::O_NONBLOCK | libc::O_CLOEXEC,
            ),
            "open /dev/net/tun",
        )?;
        let mut ifr = IfReq {
            name: [0; libc::IFNAMSIZ],
            flags: IFF_TUN | IFF_NO_PI,
            _pad: [0; 22],
        };
        for (d, s) in ifr.name.iter_mut().zip(dev.bytes()) {
            *d = s as libc::c_char;
        }
        check(
            libc::ioctl(fd, TUNSETIFF as _, &mut ifr as *mut IfReq),
            &format!("TUNSETIFF {dev} in {ns}"),
        )?;
        Ok(fd)
    }
}

/// xorshift64*: the per-packet draws (jitter, loss); no need for more.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One direction of the link: packets read from `from`, written to `to` when due.
struct Direction {
    from: RawFd,
    to: RawFd,
    queue: VecDeque<(u64, Vec<u8>)>,
    last_due: u64,
}

impl Direction {
    /// Read every packet waiting on `from`; queue the ones not lost.
    fn read_all(&mut self, args: &Args, rng: &mut Rng, buf: &mut [u8]) -> io::Result<()> {
        loop {
            // SAFETY: `buf` is valid for its length.
            let n = unsafe { libc::read(self.from, buf.as_mut_ptr().cast(), buf.len()) };
            if n < 0 {
                let e = io::Error::last_os_error();
                return match e.kind() {
                    io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted => Ok(()),
                    _ => Err(e),
                };
            }
            let now = now_ns();
            if args.loss > 0.0 && rng.unit() * 100.0 < args.loss {
                continue;
            }
            let delay = if args.jitter_ns > 0 {
                let j = (rng.unit() * 2.0 - 1.0) * args.jitter_ns as f64;
                (args.delay_ns as f64 + j).max(0.0) as u64
            } else {
                args.delay_ns
            };
            let due = (now + delay).max(self.last_due);
            self.last_due = due;
            if self.queue.len() < QUEUE_LIMIT {
                self.queue.push_back((due, buf[..n as usize].to_vec()));
            }
        }
    }

    /// Write the packets that are due; the time of the next one.
    fn send_due(&mut self, now: u64) -> Option<u64> {
        while let Some((due, _)) = self.queue.front() {
            if *due > now {
                return Some(*due);
            }
            let (_, p) = self.queue.pop_front().unwrap();
            // SAFETY: `p` is valid for its length. A full device queue drops the packet, as a
            // full qdisc would.
            unsafe { libc::write(self.to, p.as_ptr().cast(), p.len()) };
        }
        None
    }
}

fn main() {
    let args = parse_args();
    let (fa, fb) = match (open_tun(&args.a, &args.dev), open_tun(&args.b, &args.dev)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("dfav-linkem: {e}");
            std::process::exit(1)
        }
    };
    // SAFETY: prctl with an integer argument.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    eprintln!(
        "dfav-linkem: {a}/{dev} <-> {b}/{dev}: delay {d} µs, jitter {j} µs, loss {l} % each way",
        a = args.a,
        b = args.b,
        dev = args.dev,
        d = args.delay_ns as f64 / 1000.0,
        j = args.jitter_ns as f64 / 1000.0,
        l = args.loss
    );
    let mut dirs = [
        Direction {
            from: fa,
            to: fb,
            queue: VecDeque::new(),
            last_due: 0,
        },
        Direction {
            from: fb,
            to: fa,
            queue: VecDeque::new(),
            last_due: 0,
        },
    ];
    let mut rng = Rng(args.seed);
    let mut buf = vec![0u8; 65536];
    loop {
        let now = now_ns();
        let next = dirs.iter_mut().filter_map(|d| d.send_due(now)).min();
        let mut pfd = [
            libc::pollfd {
                fd: fa,
                events: libc::POLLIN,
                revents: 0,
            },
            libc::pollfd {
                fd: fb,
                events: libc::POLLIN,
                revents: 0,
            },
        ];
        let timeout = next.map(|due| {
            let wait = due.saturating_sub(now_ns());
            libc::timespec {
                tv_sec: (wait / 1_000_000_000) as libc::time_t,
                tv_nsec: (wait % 1_000_000_000) as libc::c_long,
            }
        });
        let tp = timeout
            .as_ref()
            .map_or(std::ptr::null(), |t| t as *const libc::timespec);
        // SAFETY: two valid pollfds, a valid or null timespec, no signal mask.
        let r = unsafe { libc::ppoll(pfd.as_mut_ptr(), 2, tp, std::ptr::null()) };
        if r < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                continue;
            }
            eprintln!("dfav-linkem: ppoll: {e}");
            std::process::exit(1);
        }
        for (i, p) in pfd.iter().enumerate() {
            if p.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0 {
                eprintln!("dfav-linkem: device of side {} gone", ["a", "b"][i]);
                std::process::exit(1);
            }
            if p.revents & libc::POLLIN != 0 {
                if let Err(e) = dirs[i].read_all(&args, &mut rng, &mut buf) {
                    eprintln!("dfav-linkem: read: {e}");
                    std::process::exit(1);
                }
            }
        }
    }
}
