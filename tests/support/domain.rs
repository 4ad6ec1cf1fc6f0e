//! Private ROS domains for the tests, from one allocator (the same scheme as
//! `tests/python/domains.py`): `ROS_DOMAIN_ID` (default 77) is the run's first domain and
//! `CLOTH_SIM_DOMAIN_COUNT` (default 16) domains from it are the run's. A domain is leased by
//! an exclusive `flock(2)` on `<tmp>/cloth_sim_domains/domain-<N>.lock`, host-wide: tests that
//! run at the same time, in this run or another on the same host, never share a domain, and a
//! killed test leaves no stale lease (the kernel drops the lock with the process).

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The highest ROS_DOMAIN_ID whose ports fit (ROS 2 documents 0-232).
const MAX_DOMAIN: u16 = 232;
const WAIT: Duration = Duration::from_secs(120);

/// A leased domain; dropping it frees the domain.
#[derive(Debug)]
pub struct Domain {
    /// The ROS_DOMAIN_ID.
    pub id: u16,
    _lock: File,
}

fn env_number(name: &str, default: u16) -> u16 {
    match std::env::var(name) {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v}: not a number")),
        _ => default,
    }
}

/// The run's domains.
pub fn domain_range() -> std::ops::RangeInclusive<u16> {
    let base = env_number("ROS_DOMAIN_ID", 77);
    let count = env_number("CLOTH_SIM_DOMAIN_COUNT", 16).max(1);
    assert!(
        base <= MAX_DOMAIN,
        "ROS_DOMAIN_ID {base}: at most {MAX_DOMAIN}"
    );
    base..=(base.saturating_add(count - 1)).min(MAX_DOMAIN)
}

fn lock_dir() -> PathBuf {
    std::env::temp_dir().join("cloth_sim_domains")
}

fn try_lease(id: u16) -> Option<Domain> {
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(lock_dir().join(format!("domain-{id}.lock")))
        .ok()?;
    // SAFETY: flock on a file descriptor this function owns; no memory is involved.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    (r == 0).then_some(Domain { id, _lock: file })
}

/// A domain of the run nobody else holds; waits (bounded) while all are taken.
pub fn domain() -> Domain {
    std::fs::create_dir_all(lock_dir()).expect("the domain lock folder");
    let start = Instant::now();
    loop {
        if let Some(d) = domain_range().find_map(try_lease) {
            return d;
        }
        if start.elapsed() > WAIT {
            let r = domain_range();
            panic!(
                "no free ROS domain in {}-{} after {WAIT:?} (leases in {}); raise \
                 CLOTH_SIM_DOMAIN_COUNT",
                r.start(),
                r.end(),
                lock_dir().display()
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}
