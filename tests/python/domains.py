"""domains.py: the tests' ROS_DOMAIN_ID allocator (the same scheme as tests/support/domain.rs).

ROS_DOMAIN_ID (default 77) is the first domain of the run; CLOTH_SIM_DOMAIN_COUNT (default 16)
domains from it are the run's. A domain is leased by holding an exclusive flock(2) on
<tmp>/cloth_sim_domains/domain-<N>.lock, host-wide: two runs on one host (even with the same
ROS_DOMAIN_ID) never share a domain, and a killed test leaves no stale lease (the kernel drops
the lock with the process).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "cloth_sim_domains"
MAX_DOMAIN = 232  # the highest ROS_DOMAIN_ID whose ports fit (ROS 2 documents 0-232)


def domain_range() -> range:
    """The run's domains: ROS_DOMAIN_ID .. + CLOTH_SIM_DOMAIN_COUNT, capped at 232."""
    base = int(os.environ.get("ROS_DOMAIN_ID") or "77")
    count = int(os.environ.get("CLOTH_SIM_DOMAIN_COUNT") or "16")
    if not 0 <= base <= MAX_DOMAIN or count < 1:
        raise ValueError(f"ROS_DOMAIN_ID {base} / CLOTH_SIM_DOMAIN_COUNT {count}: need 0-232 and >= 1")
    return range(base, min(base + count, MAX_DOMAIN + 1))


class DomainLease:
    """One leased domain; `release()` (or process exit) frees it."""

    def __init__(self, timeout: float = 120.0):
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        deadline = time.monotonic() + timeout
        while True:
            for d in domain_range():
                fd = os.open(LOCK_DIR / f"domain-{d}.lock", os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    continue
                self.domain, self._fd = d, fd
                return
            if time.monotonic() > deadline:
                r = domain_range()
                raise TimeoutError(f"no free ROS domain in {r.start}-{r.stop - 1} after {timeout:.0f} s "
                                   f"(leases in {LOCK_DIR}; raise CLOTH_SIM_DOMAIN_COUNT)")
            time.sleep(0.2)

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
