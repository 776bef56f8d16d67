//! What a transport asks of its host: free space on a file system (shared memory), and the
//! open-file limit. A shared-memory transport keeps several file descriptors per connected
//! peer (memory segments, the zero-copy connection, the event socket, service files), so a
//! coordinator connected to 100 agents needs several hundred. Every role raises its soft
//! `RLIMIT_NOFILE` to the hard limit at start and says clearly when even that is too low.

use tracing::{debug, warn};

/// Raises the soft open-file limit to the hard one; returns the (soft, hard) limits now in
/// force, or `None` if they cannot be read.
#[allow(unsafe_code)] // getrlimit/setrlimit
pub fn raise_nofile() -> Option<(u64, u64)> {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit/setrlimit only read/write the struct passed.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) != 0 {
            return None;
        }
        if lim.rlim_cur < lim.rlim_max {
            let want = libc::rlimit { rlim_cur: lim.rlim_max, rlim_max: lim.rlim_max };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &want) == 0 {
                lim = want;
            }
        }
    }
    Some((lim.rlim_cur, lim.rlim_max))
}

/// Raises the limit and checks it against `needed`: returns an explanation when it is too low.
pub fn ensure_nofile(role: &str, needed: u64) -> Result<(), String> {
    match raise_nofile() {
        Some((soft, hard)) if soft >= needed => {
            debug!(soft, hard, needed, "open-file limit");
            Ok(())
        }
        Some((soft, hard)) => Err(format!(
            "{role}: needs about {needed} open files but RLIMIT_NOFILE is {soft} (hard limit {hard}); \
             raise it (`ulimit -n {needed}`, or the hard limit in /etc/security/limits.conf or the \
             service manager) and start again"
        )),
        None => {
            warn!("{role}: cannot read RLIMIT_NOFILE; going on");
            Ok(())
        }
    }
}

/// Free bytes of the file system holding `path`, for an unprivileged writer; `None` if it
/// cannot be asked.
#[allow(unsafe_code)] // statvfs
pub fn free_bytes(path: &std::path::Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    // SAFETY: statvfs only writes into the struct we own; the path is a valid C string.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        return None;
    }
    Some(s.f_bavail as u64 * s.f_frsize as u64)
}
