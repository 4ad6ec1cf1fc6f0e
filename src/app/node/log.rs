//! The node's logger (stderr as rcutils prints it, and `/rosout` lines queued for the loop),
//! rate-limited warnings, and the shutdown signal.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use log::{warn, LevelFilter};

use super::pacing::wall_now;
use super::NodeError;

/// Lines for `/rosout`, queued by the logger and taken by the loop (the logger cannot reach
/// the node itself).
pub type RosoutQueue = Mutex<Vec<(log::Level, String)>>;

/// Logs as rcutils prints: `[LEVEL] [stamp] [node.name]: text`.
pub struct NodeLogger {
    level: LevelFilter,
    name: Mutex<String>,
    rosout: Option<RosoutQueue>,
}

impl NodeLogger {
    /// Names the node in every later line (`ns.name`, as rcutils shows a namespaced node).
    pub fn set_node_name(&self, fqn: &str) {
        if let Ok(mut n) = self.name.lock() {
            *n = fqn.trim_start_matches('/').replace('/', ".");
        }
    }

    /// The `/rosout` queue, if `/rosout` is on.
    pub fn rosout(&self) -> Option<&RosoutQueue> {
        self.rosout.as_ref()
    }
}

impl log::Log for NodeLogger {
    fn enabled(&self, meta: &log::Metadata) -> bool {
        // The DDS layers are chatty even in warnings (discovery noise): shown only when
        // debugging.
        if meta.target().starts_with("cloth") {
            meta.level() <= self.level
        } else {
            self.level >= LevelFilter::Debug && meta.level() <= LevelFilter::Warn
        }
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let name = self.name.lock().map(|n| n.clone()).unwrap_or_default();
        let level = match record.level() {
            log::Level::Error => "ERROR",
            log::Level::Warn => "WARN",
            log::Level::Info => "INFO",
            log::Level::Debug | log::Level::Trace => "DEBUG",
        };
        let line = format!(
            "[{level}] [{:.6}] [{name}]: {}\n",
            wall_now(),
            record.args()
        );
        let _ = std::io::stderr().write_all(line.as_bytes());
        if record.target().starts_with("cloth") {
            if let Some(q) = &self.rosout {
                if let Ok(mut q) = q.lock() {
                    // Bounded: a loop that stopped draining must not grow memory.
                    if q.len() < 1000 {
                        q.push((record.level(), record.args().to_string()));
                    }
                }
            }
        }
    }

    fn flush(&self) {}
}

/// Installs the process's logger at `level`, named `name` until
/// [`NodeLogger::set_node_name`]; with `rosout` its lines are queued for `/rosout` too.
pub fn install_logger(level: LevelFilter, rosout: bool, name: &str) -> &'static NodeLogger {
    let logger: &'static NodeLogger = Box::leak(Box::new(NodeLogger {
        level,
        name: Mutex::new(name.to_string()),
        rosout: rosout.then(|| Mutex::new(Vec::new())),
    }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level.max(LevelFilter::Warn));
    }
    logger
}

/// A log line allowed at most once per interval; what was suppressed is counted into the
/// next one.
#[derive(Clone, Debug)]
pub struct RateLimited {
    interval_s: f64,
    last: Option<f64>,
    suppressed: u64,
}

impl RateLimited {
    /// At most one line per `interval_s` seconds.
    pub fn new(interval_s: f64) -> Self {
        RateLimited {
            interval_s,
            last: None,
            suppressed: 0,
        }
    }

    /// True (and the interval restarted) when a report is due at `now`.
    pub fn due(&mut self, now: f64) -> bool {
        if self.last.is_some_and(|t| now - t < self.interval_s) {
            return false;
        }
        self.last = Some(now);
        true
    }

    /// Warns `text()` if due at `now`, with the count of the lines suppressed since.
    pub fn warn(&mut self, now: f64, text: impl FnOnce() -> String) {
        if self.last.is_some_and(|t| now - t < self.interval_s) {
            self.suppressed += 1;
            return;
        }
        let more = std::mem::take(&mut self.suppressed);
        if more > 0 {
            warn!("{} ({more} more since the last report)", text());
        } else {
            warn!("{}", text());
        }
        self.last = Some(now);
    }
}

/// A flag set by SIGINT or SIGTERM, watched by a small runtime on its own thread.
pub fn shutdown_flag() -> Result<Arc<AtomicBool>, NodeError> {
    let flag = Arc::new(AtomicBool::new(false));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| NodeError::setup("cannot start the signal runtime", e))?;
    let set = Arc::clone(&flag);
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            rt.block_on(async move {
                #[cfg(unix)]
                {
                    use tokio::signal::unix::{signal, SignalKind};
                    let (Ok(mut term), Ok(mut int)) = (
                        signal(SignalKind::terminate()),
                        signal(SignalKind::interrupt()),
                    ) else {
                        return;
                    };
                    tokio::select! {
                        _ = term.recv() => {}
                        _ = int.recv() => {}
                    }
                }
                #[cfg(not(unix))]
                {
                    let _ = tokio::signal::ctrl_c().await;
                }
                set.store(true, Ordering::SeqCst);
            })
        })
        .map_err(|e| NodeError::setup("cannot start the signal thread", e))?;
    Ok(flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rate_limited_report_is_due_once_per_interval() {
        let mut r = RateLimited::new(5.0);
        assert!(r.due(100.0));
        assert!(!r.due(104.9));
        assert!(r.due(105.0));
        r.warn(106.0, || unreachable!("suppressed lines are not formatted"));
        assert_eq!(r.suppressed, 1);
        r.warn(110.0, || "shown".to_string());
        assert_eq!(r.suppressed, 0);
    }
}
