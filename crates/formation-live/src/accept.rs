//! The acceptor thread: takes connections, starts one thread per client up to `max_clients`,
//! answers the rest `503 Service Unavailable`, and joins every client thread when it stops.
//!
//! The listener is non-blocking and polled every `interval`, so stopping never depends on a
//! connection reaching the socket.

use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::registry::Shared;

/// How long a refused connection may take to send its request before the answer.
const REFUSE_WAIT: Duration = Duration::from_millis(50);

/// Runs until `shared.stop`; returns the panic messages of client threads that panicked.
pub(crate) fn run(listener: TcpListener, shared: Arc<Shared>) -> Vec<String> {
    let mut clients: Vec<JoinHandle<()>> = Vec::new();
    let mut panics = Vec::new();
    let mut next = 0u64;
    while !shared.stop.load(Relaxed) {
        reap(&mut clients, &mut panics, false);
        match listener.accept() {
            Ok((stream, addr)) => {
                if let Some(handle) = admit(stream, addr, &shared, next) {
                    clients.push(handle);
                    next += 1;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(shared.opts.interval),
            Err(e) => {
                // Out of file descriptors, a connection reset before it was taken: keep going.
                tracing::warn!(error = %e, "live server: accept failed");
                std::thread::sleep(shared.opts.interval);
            }
        }
    }
    drop(listener);
    shared.wake_all();
    reap(&mut clients, &mut panics, true);
    panics
}

/// Starts a client's thread, or refuses the connection when `max_clients` are served.
fn admit(stream: TcpStream, addr: SocketAddr, shared: &Arc<Shared>, n: u64) -> Option<JoinHandle<()>> {
    if shared.active.load(Relaxed) >= shared.opts.max_clients {
        shared.refused.fetch_add(1, Relaxed);
        tracing::warn!(client = %addr, max = shared.opts.max_clients, "live server full: connection refused");
        refuse(stream, shared.opts.max_clients);
        return None;
    }
    shared.active.fetch_add(1, Relaxed);
    shared.accepted.fetch_add(1, Relaxed);
    let s = shared.clone();
    let spawned = std::thread::Builder::new().name(format!("live-client-{n}")).spawn(move || {
        let _guard = Active(&s);
        crate::client::serve(stream, addr, &s);
    });
    match spawned {
        Ok(handle) => Some(handle),
        Err(e) => {
            // The closure (and its guard) never ran.
            shared.active.fetch_sub(1, Relaxed);
            tracing::warn!(client = %addr, error = %e, "live server: cannot start a client thread");
            None
        }
    }
}

/// Counts a connection out when its thread ends, however it ends.
struct Active<'a>(&'a Shared);

impl Drop for Active<'_> {
    fn drop(&mut self) {
        self.0.active.fetch_sub(1, Relaxed);
    }
}

/// Answers an HTTP 503 naming the limit, after reading (and ignoring) what the client sent, so
/// that the close is a clean FIN the client reads the answer before.
fn refuse(mut stream: TcpStream, max: usize) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(REFUSE_WAIT));
    let _ = stream.set_write_timeout(Some(REFUSE_WAIT));
    let mut request = [0u8; 4096];
    let _ = stream.read(&mut request);
    let body = format!("too many clients: this server takes at most {max}\n");
    let answer = format!(
        "HTTP/1.1 503 Service Unavailable\r\nConnection: close\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let _ = stream.write_all(answer.as_bytes());
    let _ = stream.shutdown(Shutdown::Write);
}

/// Joins the client threads that ended (all of them, waiting, when `all`).
fn reap(clients: &mut Vec<JoinHandle<()>>, panics: &mut Vec<String>, all: bool) {
    let mut i = 0;
    while i < clients.len() {
        if all || clients[i].is_finished() {
            if let Err(p) = clients.swap_remove(i).join() {
                panics.push(panic_message(&p));
            }
        } else {
            i += 1;
        }
    }
}

/// The text of a panic payload.
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}
