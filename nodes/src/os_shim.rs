//! Two corrections at the libc boundary for RustDDS 0.15.1, in the node processes only.
//!
//! RustDDS gives no way to choose the address its sockets bind to, and its two event loops
//! (the participant's and discovery's) end for good on any error of their poll. Both are
//! fixed here by defining the C functions `bind` and `epoll_wait` in the node binaries:
//! the binary's own definitions take precedence over libc's for every call made by the
//! Rust code linked into it (std, socket2, mio), and they reach the kernel by the raw
//! system calls. Nothing else in a process calls them differently.
//!
//! - **`bind`**: once [`restrict_to_loopback`] has been called (the participant is made
//!   for `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`), a bind to the wildcard address
//!   (0.0.0.0 or ::) binds to the loopback (127.0.0.1 or ::1) instead. RustDDS binds its
//!   four listeners and its sender to 0.0.0.0 even when told to use 127.0.0.1 only
//!   (`with_only_networks`), so without this a remote host could send to every DDS port
//!   of the graph. Its multicast listeners lose nothing: the loopback has no multicast
//!   here, and same-host discovery goes by unicast to 127.0.0.1.
//! - **`epoll_wait`**: a wait interrupted by a signal (EINTR) is resumed with the time that
//!   remains. Linux returns EINTR from epoll after a process is stopped and continued
//!   (SIGSTOP/SIGCONT, a debugger, Ctrl-Z) even with no handler installed, and RustDDS's
//!   loops then stop: the node ran on, but nothing it wrote was sent again, which is how a
//!   0.3 s pause used to kill the graph. Resuming the wait is what every poll loop that
//!   survives signals does.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use libc::{c_int, sockaddr, sockaddr_in, sockaddr_in6, socklen_t};

static LOOPBACK_ONLY: AtomicBool = AtomicBool::new(false);

/// From now on, binds to the wildcard address in this process go to the loopback.
///
/// Call before the DDS participant is built. It cannot be undone: the sockets made before
/// and after must agree.
pub fn restrict_to_loopback() {
    install();
    LOOPBACK_ONLY.store(true, Ordering::SeqCst);
}

/// Whether [`restrict_to_loopback`] has been called in this process.
pub fn loopback_only() -> bool {
    LOOPBACK_ONLY.load(Ordering::SeqCst)
}

/// Makes sure this module's C definitions are linked into the binary.
///
/// The linker takes an object from the library's archive only when something refers to
/// it; referring to both functions here ties them to the participant's construction.
pub fn install() {
    std::hint::black_box(bind as *const ());
    std::hint::black_box(epoll_wait as *const ());
}

/// The address a bind to `addr` should use: the loopback in place of the wildcard when
/// the process is restricted to it, otherwise `None` (bind as asked).
fn loopback_in_place_of_wildcard(addr: &std::net::SocketAddr) -> Option<std::net::SocketAddr> {
    if !addr.ip().is_unspecified() {
        return None;
    }
    let ip: std::net::IpAddr = match addr {
        std::net::SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
        std::net::SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
    };
    Some(std::net::SocketAddr::new(ip, addr.port()))
}

fn raw_bind(fd: c_int, addr: *const sockaddr, len: socklen_t) -> c_int {
    // SAFETY: the arguments are passed through unchanged from the caller of bind, or point
    // at a local sockaddr of the length given; the kernel validates both.
    unsafe { libc::syscall(libc::SYS_bind, fd, addr, len) as c_int }
}

/// libc's `bind`, with the wildcard replaced by the loopback after
/// [`restrict_to_loopback`].
///
/// # Safety
///
/// As libc's `bind`: `addr` points at `len` readable bytes of a socket address.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bind(fd: c_int, addr: *const sockaddr, len: socklen_t) -> c_int {
    if !LOOPBACK_ONLY.load(Ordering::Relaxed) || addr.is_null() {
        return raw_bind(fd, addr, len);
    }
    let len_bytes = len as usize;
    // SAFETY: `addr` is non-null and points at `len` bytes (the caller's contract); the
    // family is read first and the whole struct only when `len` covers it.
    let family = c_int::from(unsafe { std::ptr::read_unaligned(addr) }.sa_family);
    if family == libc::AF_INET && len_bytes >= std::mem::size_of::<sockaddr_in>() {
        // SAFETY: as above, `len` covers a sockaddr_in.
        let mut v4 = unsafe { std::ptr::read_unaligned(addr.cast::<sockaddr_in>()) };
        let asked = std::net::SocketAddr::new(
            std::net::Ipv4Addr::from(u32::from_be(v4.sin_addr.s_addr)).into(),
            u16::from_be(v4.sin_port),
        );
        if let Some(std::net::SocketAddr::V4(to)) = loopback_in_place_of_wildcard(&asked) {
            v4.sin_addr.s_addr = u32::from(*to.ip()).to_be();
            let size = std::mem::size_of::<sockaddr_in>() as socklen_t;
            return raw_bind(fd, (&raw const v4).cast::<sockaddr>(), size);
        }
    } else if family == libc::AF_INET6 && len_bytes >= std::mem::size_of::<sockaddr_in6>() {
        // SAFETY: as above, `len` covers a sockaddr_in6.
        let mut v6 = unsafe { std::ptr::read_unaligned(addr.cast::<sockaddr_in6>()) };
        let asked = std::net::SocketAddr::new(
            std::net::Ipv6Addr::from(v6.sin6_addr.s6_addr).into(),
            u16::from_be(v6.sin6_port),
        );
        if let Some(std::net::SocketAddr::V6(to)) = loopback_in_place_of_wildcard(&asked) {
            v6.sin6_addr.s6_addr = to.ip().octets();
            let size = std::mem::size_of::<sockaddr_in6>() as socklen_t;
            return raw_bind(fd, (&raw const v6).cast::<sockaddr>(), size);
        }
    }
    raw_bind(fd, addr, len)
}

/// The milliseconds left of a wait of `timeout_ms` begun at `start`, as epoll counts them
/// (negative: no limit).
fn remaining_ms(timeout_ms: c_int, start: Instant, now: Instant) -> c_int {
    if timeout_ms < 0 {
        return timeout_ms;
    }
    let total = Duration::from_millis(timeout_ms as u64);
    let left = total.saturating_sub(now.saturating_duration_since(start));
    // Rounded up, so that a wait never ends before its deadline.
    left.as_micros().div_ceil(1000) as c_int
}

/// libc's `epoll_wait`, resumed with the remaining time when a signal interrupts it.
///
/// # Safety
///
/// As libc's `epoll_wait`: `events` points at `maxevents` writable `epoll_event`s.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn epoll_wait(
    epfd: c_int,
    events: *mut libc::epoll_event,
    maxevents: c_int,
    timeout_ms: c_int,
) -> c_int {
    let start = Instant::now();
    let mut wait_ms = timeout_ms;
    loop {
        // SAFETY: the caller's arguments, passed through; epoll_pwait with a null signal
        // mask is epoll_wait (and exists on every Linux architecture, unlike epoll_wait).
        let n = unsafe {
            libc::syscall(
                libc::SYS_epoll_pwait,
                epfd,
                events,
                maxevents,
                wait_ms,
                std::ptr::null::<libc::sigset_t>(),
                0usize,
            )
        } as c_int;
        if n >= 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::EINTR) {
            return n;
        }
        wait_ms = remaining_ms(timeout_ms, start, Instant::now());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_wildcard_is_replaced() {
        let any4: std::net::SocketAddr = "0.0.0.0:7410".parse().unwrap();
        let any6: std::net::SocketAddr = "[::]:7411".parse().unwrap();
        let lan: std::net::SocketAddr = "10.0.0.5:7412".parse().unwrap();
        let group: std::net::SocketAddr = "239.255.0.1:7400".parse().unwrap();
        assert_eq!(
            loopback_in_place_of_wildcard(&any4),
            Some("127.0.0.1:7410".parse().unwrap())
        );
        assert_eq!(
            loopback_in_place_of_wildcard(&any6),
            Some("[::1]:7411".parse().unwrap())
        );
        assert_eq!(loopback_in_place_of_wildcard(&lan), None);
        assert_eq!(loopback_in_place_of_wildcard(&group), None);
    }

    #[test]
    fn the_remaining_wait_counts_down_and_rounds_up() {
        let start = Instant::now();
        assert_eq!(remaining_ms(-1, start, start + Duration::from_secs(9)), -1);
        assert_eq!(remaining_ms(100, start, start), 100);
        assert_eq!(
            remaining_ms(100, start, start + Duration::from_micros(30_500)),
            70
        );
        assert_eq!(
            remaining_ms(100, start, start + Duration::from_millis(150)),
            0
        );
        assert_eq!(remaining_ms(0, start, start), 0);
    }

    #[test]
    fn a_wait_interrupted_by_a_signal_runs_to_its_timeout() {
        // A handler without SA_RESTART makes epoll_wait fail with EINTR, as a stop and a
        // continue do; the wait must go on to its 300 ms timeout rather than return early.
        extern "C" fn ignore(_: c_int) {}
        // SAFETY: installs a handler that does nothing for SIGUSR2, in this test binary.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = ignore as *const () as usize;
            assert_eq!(
                libc::sigaction(libc::SIGUSR2, &action, std::ptr::null_mut()),
                0
            );
        }
        install();
        // SAFETY: a fresh epoll set, closed below.
        let epfd = unsafe { libc::epoll_create1(0) };
        assert!(epfd >= 0);
        // SAFETY: pthread_self of this thread, signalled from a helper thread.
        let me = unsafe { libc::pthread_self() } as usize;
        let signaller = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            // SAFETY: the waiting thread is alive until the wait below returns.
            unsafe { libc::pthread_kill(me as libc::pthread_t, libc::SIGUSR2) };
        });
        let mut events = [libc::epoll_event { events: 0, u64: 0 }; 4];
        let start = Instant::now();
        // SAFETY: four writable events.
        let n = unsafe { epoll_wait(epfd, events.as_mut_ptr(), 4, 300) };
        let waited = start.elapsed();
        signaller.join().unwrap();
        // SAFETY: our own descriptor.
        unsafe { libc::close(epfd) };
        assert_eq!(
            n,
            0,
            "the wait ended with {n} ({:?})",
            std::io::Error::last_os_error()
        );
        assert!(
            waited >= Duration::from_millis(300),
            "returned after {waited:?}"
        );
    }
}
