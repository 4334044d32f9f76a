//! The real binary's edges: `mtsp healthcheck` finds the server where `MTSP_LISTEN` puts it,
//! and logs written to a pipe are plain text.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::helpers::spawn_app;

/// Runs `mtsp healthcheck` with exactly these environment variables of its own.
fn healthcheck(env: &[(&str, String)]) -> bool {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_mtsp"));
    cmd.args(["healthcheck", "--timeout-s", "2"])
        .env_remove("MTSP_LISTEN")
        .env_remove("MTSP_HEALTHCHECK_URL")
        .stderr(Stdio::null());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.status().expect("the binary runs").success()
}

#[tokio::test]
async fn healthcheck_follows_mtsp_listen_and_the_url_overrides_it() {
    let app = spawn_app().await;
    let port = app.addr.port();
    // A port nothing listens on: bound, then released.
    let closed = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let live = tokio::task::spawn_blocking(move || {
        (
            healthcheck(&[("MTSP_LISTEN", format!("127.0.0.1:{port}"))]),
            healthcheck(&[("MTSP_LISTEN", format!("0.0.0.0:{port}"))]),
            healthcheck(&[("MTSP_LISTEN", format!("[::]:{port}"))]),
            healthcheck(&[("MTSP_LISTEN", format!("127.0.0.1:{closed}"))]),
            healthcheck(&[
                ("MTSP_LISTEN", format!("127.0.0.1:{closed}")),
                (
                    "MTSP_HEALTHCHECK_URL",
                    format!("http://127.0.0.1:{port}/readyz"),
                ),
            ]),
            healthcheck(&[
                ("MTSP_LISTEN", format!("127.0.0.1:{port}")),
                (
                    "MTSP_HEALTHCHECK_URL",
                    format!("http://127.0.0.1:{port}/nope"),
                ),
            ]),
        )
    })
    .await
    .unwrap();
    assert_eq!(
        live,
        (true, true, true, false, true, false),
        "(listen, 0.0.0.0, [::], closed port, url over listen, url to a 404)"
    );
}

#[tokio::test]
async fn logs_to_a_pipe_carry_no_colour_codes() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["serve", "--listen", "127.0.0.1:0", "--workers", "1"])
        .env("RUST_LOG", "info")
        .env("MTSP_DATABASE_URL", "sqlite::memory:")
        .env_remove("NO_COLOR")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let stderr = child.stderr.take().unwrap();
    let read = tokio::task::spawn_blocking(move || {
        let mut seen = Vec::new();
        for line in BufReader::new(stderr).lines() {
            let line = line.unwrap();
            let done = line.contains("listening");
            seen.push(line);
            if done {
                break;
            }
        }
        seen
    });
    let lines = tokio::time::timeout(Duration::from_secs(30), read)
        .await
        .expect("the server logs that it listens")
        .unwrap();
    let _ = child.kill();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() && started.elapsed() < Duration::from_secs(10) {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(
        lines.last().is_some_and(|l| l.contains("listening")),
        "{lines:?}"
    );
    for line in &lines {
        assert!(!line.contains('\u{1b}'), "an escape code in {line:?}");
    }
}
