//! The physics clock: absolute deadlines t0 + k * period, so sim time stays locked to wall
//! time. A late tick is counted and caught up (the next deadlines are already due), never
//! dropped, and the schedule never drifts. The clock is a trait so the ticker is tested on
//! a mock clock.

/// A monotonic clock that can sleep until an absolute time.
pub trait Clock {
    /// Nanoseconds on a monotonic time base.
    fn now_ns(&self) -> u64;
    /// Sleep until `deadline_ns` (returns at once if it has passed). No busy-waiting.
    fn sleep_until_ns(&self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC with `clock_nanosleep(TIMER_ABSTIME)`: the kernel wakes the thread at the
/// absolute deadline, so oversleeping one tick never shifts the next.
#[derive(Clone, Copy, Debug, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes into the timespec we own.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    }

    fn sleep_until_ns(&self, deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: plain syscall on a timespec we own; EINTR is retried.
            let r = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            if r != libc::EINTR {
                break;
            }
        }
    }
}

/// What one tick saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    /// Tick number, from 1.
    pub k: u64,
    /// Its absolute deadline.
    pub deadline_ns: u64,
    /// How late it woke (0 if on time).
    pub lateness_ns: u64,
}

/// A drift-free fixed-rate ticker.
#[derive(Debug)]
pub struct Ticker<C: Clock> {
    pub clock: C,
    t0_ns: u64,
    rate_hz: u64,
    k: u64,
    /// Ticks that woke more than one period late.
    pub missed: u64,
}

impl<C: Clock> Ticker<C> {
    /// Start now; the first deadline is one period away.
    pub fn start(clock: C, rate_hz: u64) -> Self {
        let t0_ns = clock.now_ns();
        Ticker {
            clock,
            t0_ns,
            rate_hz: rate_hz.max(1),
            k: 0,
            missed: 0,
        }
    }

    /// The absolute deadline of tick k: t0 + k * 1e9 / rate, exact in integers.
    pub fn deadline_ns(&self, k: u64) -> u64 {
        self.t0_ns + ((k as u128 * 1_000_000_000u128) / self.rate_hz as u128) as u64
    }

    pub fn period_ns(&self) -> u64 {
        1_000_000_000 / self.rate_hz
    }

    pub fn t0_ns(&self) -> u64 {
        self.t0_ns
    }

    /// Sleep until the next deadline and report the tick.
    pub fn wait_next(&mut self) -> Tick {
        self.k += 1;
        let deadline_ns = self.deadline_ns(self.k);
        self.clock.sleep_until_ns(deadline_ns);
        let now = self.clock.now_ns();
        let lateness_ns = now.saturating_sub(deadline_ns);
        if lateness_ns > self.period_ns() {
            self.missed += 1;
        }
        Tick {
            k: self.k,
            deadline_ns,
            lateness_ns,
        }
    }

    /// Wall time since the start.
    pub fn elapsed_ns(&self) -> u64 {
        self.clock.now_ns().saturating_sub(self.t0_ns)
    }
}

/// Ask for SCHED_FIFO on the calling thread; returns what happened, for the run summary.
pub fn request_realtime_priority(priority: i32) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self() is the calling thread; the param struct is ours.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {priority} refused ({}); running at normal priority",
            std::io::Error::from_raw_os_error(r)
        ))
    }
}

/// The CPUs this process may run on (`sched_getaffinity`), ascending.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; sched_getaffinity fills the set we own.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// Where the threads of a realtime run go: the physics thread alone on one CPU, the link
/// threads (and a loopback emulator) on the others, so that their system calls and wake-ups
/// never delay a tick. None with a single CPU.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CpuPlan {
    pub physics: usize,
    pub others: Vec<usize>,
}

impl CpuPlan {
    /// The physics thread takes the last allowed CPU (CPU 0 takes most device interrupts).
    pub fn from_allowed(cpus: &[usize]) -> Option<CpuPlan> {
        let (&physics, others) = cpus.split_last()?;
        (!others.is_empty()).then(|| CpuPlan {
            physics,
            others: others.to_vec(),
        })
    }

    /// The plan for this process's CPUs.
    pub fn current() -> Option<CpuPlan> {
        Self::from_allowed(&allowed_cpus())
    }
}

/// Pin the calling thread to `cpus` (`sched_setaffinity`).
pub fn pin_current_thread(cpus: &[usize]) -> Result<(), String> {
    // SAFETY: as in allowed_cpus; tid 0 is the calling thread.
    let r = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if r == 0 {
        Ok(())
    } else {
        Err(format!(
            "pinning to CPU {cpus:?} refused ({})",
            std::io::Error::last_os_error()
        ))
    }
}

/// Lock the process's memory, present and future (`mlockall`), so that no page the physics
/// thread touches is paged out or faulted in during the flight. Undo with [`unlock_memory`].
pub fn lock_memory() -> Result<(), String> {
    // SAFETY: plain syscall.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "mlockall refused ({})",
            std::io::Error::last_os_error()
        ))
    }
}

pub fn unlock_memory() {
    // SAFETY: plain syscall.
    unsafe { libc::munlockall() };
}

/// Touch `bytes` of the calling thread's stack so that its pages are present before the
/// first tick (mlockall covers this when it was granted).
#[inline(never)]
pub fn prefault_stack() {
    let mut a = [0u8; 128 * 1024];
    for i in (0..a.len()).step_by(4096) {
        a[i] = 1;
    }
    std::hint::black_box(&mut a);
}

/// A PM QoS request that holds the CPUs' wake-up latency at 0 (`/dev/cpu_dma_latency`, as
/// cyclictest does) while it lives: idle CPUs poll instead of halting, so a wake-up (the
/// physics thread's tick, the board's answer on the other CPU) does not pay for waking a
/// halted virtual CPU. The request ends when this is dropped (the file is closed).
#[derive(Debug)]
pub struct CpuLatencyHold {
    _file: std::fs::File,
}

/// Ask for [`CpuLatencyHold`]; the error says why not (the device needs root).
pub fn hold_cpu_latency_zero() -> Result<CpuLatencyHold, String> {
    use std::io::Write;
    const PATH: &str = "/dev/cpu_dma_latency";
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(PATH)
        .map_err(|e| format!("{PATH} refused ({e})"))?;
    f.write_all(&0i32.to_ne_bytes())
        .map_err(|e| format!("{PATH} refused ({e})"))?;
    Ok(CpuLatencyHold { _file: f })
}

/// Timer slack of the calling thread (`PR_SET_TIMERSLACK`): the kernel may delay a
/// normal-priority thread's wake-up by up to this much (50 us by default) to batch timers.
/// SCHED_FIFO threads have none; this is for the fallback when FIFO is refused.
pub fn set_timer_slack_ns(ns: u64) -> Result<(), String> {
    // SAFETY: plain prctl on the calling thread.
    let r = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    if r == 0 {
        Ok(())
    } else {
        Err(format!(
            "PR_SET_TIMERSLACK refused ({})",
            std::io::Error::last_os_error()
        ))
    }
}

#[cfg(test)]
pub mod mock {
    use super::Clock;
    use std::cell::{Cell, RefCell};

    /// A clock that only moves when slept on, with scripted stalls.
    #[derive(Default)]
    pub struct MockClock {
        pub now: Cell<u64>,
        /// (at_or_after_ns, stall_ns): the first sleep at or after that time oversleeps.
        pub stalls: RefCell<Vec<(u64, u64)>>,
        /// Constant wake-up latency.
        pub wake_ns: u64,
    }

    impl Clock for MockClock {
        fn now_ns(&self) -> u64 {
            self.now.get()
        }
        fn sleep_until_ns(&self, deadline_ns: u64) {
            let mut t = self.now.get().max(deadline_ns) + self.wake_ns;
            let mut s = self.stalls.borrow_mut();
            if let Some(i) = s.iter().position(|&(at, _)| t >= at) {
                t += s[i].1;
                s.remove(i);
            }
            self.now.set(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::mock::MockClock;
    use super::*;

    #[test]
    fn deadlines_never_drift() {
        for rate in [1000u64, 3000, 777] {
            let mut t = Ticker::start(
                MockClock {
                    now: 5.into(),
                    ..Default::default()
                },
                rate,
            );
            let mut last = Tick {
                k: 0,
                deadline_ns: 0,
                lateness_ns: 0,
            };
            for _ in 0..1_000_000 {
                last = t.wait_next();
            }
            // after 1e6 ticks the deadline is exactly t0 + 1e6 / rate seconds
            assert_eq!(
                last.deadline_ns,
                5 + (1_000_000u128 * 1_000_000_000 / rate as u128) as u64
            );
            assert_eq!(t.missed, 0);
        }
    }

    #[test]
    fn a_stall_is_counted_and_caught_up_without_dropping_ticks() {
        let clock = MockClock {
            wake_ns: 20_000,
            ..Default::default()
        };
        clock.stalls.borrow_mut().push((100_000_000, 5_500_000)); // 5.5 ms stall at t = 100 ms
        let mut t = Ticker::start(clock, 1000);
        let mut ticks = Vec::new();
        for _ in 0..200 {
            ticks.push(t.wait_next());
        }
        // every tick number present exactly once
        assert!(ticks.iter().enumerate().all(|(i, tk)| tk.k == i as u64 + 1));
        // the stalled tick and the catch-up ticks are late by 5.5, 4.5, 3.5 ... ms
        let late: Vec<_> = ticks
            .iter()
            .filter(|tk| tk.lateness_ns > 1_000_000)
            .collect();
        assert_eq!(late.len(), 5, "{late:?}");
        assert_eq!(t.missed, 5);
        assert!(late.windows(2).all(|w| w[1].lateness_ns < w[0].lateness_ns));
        // then back on schedule: sim time (k / rate) equals wall time within the wake latency
        let end = ticks.last().unwrap();
        assert_eq!(end.lateness_ns, 20_000);
        assert_eq!(t.elapsed_ns(), 200_000_000 + 20_000);
    }

    #[test]
    fn the_real_clock_sleeps_to_an_absolute_deadline() {
        let c = MonotonicClock;
        let start = c.now_ns();
        c.sleep_until_ns(start + 2_000_000);
        let woke = c.now_ns();
        assert!(woke >= start + 2_000_000);
        // a deadline in the past returns at once
        let t = c.now_ns();
        c.sleep_until_ns(t - 1_000_000);
        assert!(c.now_ns() - t < 50_000_000);
    }

    #[test]
    fn the_cpu_plan_puts_physics_alone_on_the_last_cpu() {
        assert_eq!(CpuPlan::from_allowed(&[]), None);
        assert_eq!(CpuPlan::from_allowed(&[3]), None);
        assert_eq!(
            CpuPlan::from_allowed(&[0, 1]),
            Some(CpuPlan {
                physics: 1,
                others: vec![0]
            })
        );
        assert_eq!(
            CpuPlan::from_allowed(&[0, 2, 5]),
            Some(CpuPlan {
                physics: 5,
                others: vec![0, 2]
            })
        );
        // this process runs somewhere, and pinning a thread to where it may run works
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty());
        std::thread::spawn(move || {
            pin_current_thread(&cpus[..1]).unwrap();
            assert_eq!(allowed_cpus(), cpus[..1].to_vec());
        })
        .join()
        .unwrap();
    }

    #[test]
    fn timer_slack_can_be_set() {
        std::thread::spawn(|| {
            set_timer_slack_ns(1).unwrap();
            // SAFETY: plain prctl read-back.
            let now = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
            assert_eq!(now, 1);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn cpu_latency_hold_sets_the_qos_target_to_zero_while_it_lives() {
        use std::io::Read;
        let read = || -> Option<i32> {
            let mut b = [0u8; 4];
            std::fs::File::open("/dev/cpu_dma_latency")
                .ok()?
                .read_exact(&mut b)
                .ok()?;
            Some(i32::from_ne_bytes(b))
        };
        match hold_cpu_latency_zero() {
            Ok(hold) => {
                assert_eq!(read(), Some(0));
                drop(hold);
                // Back to the default (2000 s) unless another holder (another test) is on.
                assert!(read().is_some());
            }
            // Not root, or no such device: the error names the device.
            Err(e) => assert!(e.contains("/dev/cpu_dma_latency"), "{e}"),
        }
    }
}
