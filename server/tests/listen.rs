//! The server's connection bounds over real sockets: a connection whose headers never finish is
//! closed at the header deadline, and past the connection limit a new connection waits for a
//! slot instead of taking a file descriptor, then is answered once one frees.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use common::{TempDir, TestApp};
use mdrl_server::listen::{Limits, serve_with};

/// Starts the app on a free port with `limits`; the server lives until the test ends.
async fn start(data: &std::path::Path, limits: Limits) -> SocketAddr {
    let app = TestApp::new(data, 1);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let router = app.router.clone();
    tokio::spawn(async move {
        let _keep = app;
        serve_with(listener, router, std::future::pending(), limits).await
    });
    addr
}

/// A blocking GET of /api/health on a fresh connection, with `deadline` to answer.
fn health(addr: SocketAddr, deadline: Duration) -> std::io::Result<String> {
    let mut stream = TcpStream::connect(addr)?;
    stream.set_read_timeout(Some(deadline))?;
    stream.write_all(b"GET /api/health HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n")?;
    let mut answer = String::new();
    stream.read_to_string(&mut answer)?;
    Ok(answer)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unfinished_headers_are_cut_off_at_the_deadline() {
    let data = TempDir::new("listen-headers");
    let limits = Limits {
        max_connections: 8,
        header_read_timeout: Duration::from_millis(500),
    };
    let addr = start(&data.0, limits).await;
    let closed_after = tokio::task::spawn_blocking(move || {
        let mut stream = TcpStream::connect(addr).unwrap();
        stream
            .write_all(b"GET /api/health HTTP/1.1\r\nHost: test\r\n")
            .unwrap();
        // Never finished: the server must close it (an answer, then EOF), well before 20 s.
        stream
            .set_read_timeout(Some(Duration::from_secs(20)))
            .unwrap();
        let started = Instant::now();
        let mut rest = Vec::new();
        let read = stream.read_to_end(&mut rest);
        (read.is_ok(), started.elapsed())
    })
    .await
    .unwrap();
    assert!(closed_after.0, "the server closed the connection");
    assert!(
        closed_after.1 < Duration::from_secs(10),
        "closed after {:?}",
        closed_after.1
    );
    // The server still answers.
    let answer = tokio::task::spawn_blocking(move || health(addr, Duration::from_secs(10)))
        .await
        .unwrap()
        .unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_the_connection_limit_a_connection_waits_for_a_free_slot() {
    let data = TempDir::new("listen-limit");
    let limits = Limits {
        max_connections: 3,
        header_read_timeout: Duration::from_secs(60),
    };
    let addr = start(&data.0, limits).await;
    let answer = tokio::task::spawn_blocking(move || {
        let mut idle: Vec<TcpStream> = (0..3).map(|_| TcpStream::connect(addr).unwrap()).collect();
        // Every slot is held by an idle connection: a fourth is not served while they stay.
        let refused = health(addr, Duration::from_millis(700));
        assert!(refused.is_err(), "answered past the limit: {refused:?}");
        // One closes; a new request gets its slot.
        drop(idle.pop());
        health(addr, Duration::from_secs(10))
    })
    .await
    .unwrap()
    .unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_targets_over_the_limit_get_414_over_a_real_socket() {
    let data = TempDir::new("listen-uri");
    let addr = start(&data.0, Limits::default()).await;
    let answers = tokio::task::spawn_blocking(move || {
        [20 * 1024, 100 * 1024].map(|len| {
            let mut stream = TcpStream::connect(addr).unwrap();
            stream
                .set_read_timeout(Some(Duration::from_secs(20)))
                .unwrap();
            let request = format!(
                "GET /api/runs?q={} HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n",
                "x".repeat(len)
            );
            stream.write_all(request.as_bytes()).unwrap();
            let mut answer = String::new();
            let _ = stream.read_to_string(&mut answer);
            answer
        })
    })
    .await
    .unwrap();
    // Under 64 KiB the app answers, in JSON; over it hyper refuses the request line itself
    // (the `http` crate holds no longer URI), with the same status.
    assert!(answers[0].starts_with("HTTP/1.1 414"), "{}", answers[0]);
    assert!(answers[0].contains("\"error\""), "{}", answers[0]);
    assert!(answers[1].starts_with("HTTP/1.1 414"), "{}", answers[1]);
    assert_eq!(
        health(addr, Duration::from_secs(20))
            .unwrap()
            .lines()
            .next(),
        Some("HTTP/1.1 200 OK")
    );
}
