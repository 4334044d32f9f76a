use std::time::Duration;

use super::*;
use crate::instances::generate::{generate, Layout};
use mtsp_solver::StopSignal;

fn tiny() -> Problem {
    generate(Layout::Uniform, 2, 10, 100.0, 7)
}

fn settings(solve: SolveFn) -> Settings {
    Settings {
        workers: 1,
        queue_capacity: 4,
        solve,
        ..Settings::default()
    }
}

fn panicking(_: &Problem, _: &Options, _: &mut dyn Observer, _: &StopSignal) -> Solution {
    panic!("boom")
}

/// Waits on a watch of the stop signal: runs until cancelled.
fn until_stopped(p: &Problem, o: &Options, obs: &mut dyn Observer, stop: &StopSignal) -> Solution {
    while !stop.is_stopped() {
        std::thread::sleep(Duration::from_millis(5));
    }
    mtsp_solver::solve(p, o, obs, &StopSignal::new())
}

async fn wait(job: &Job) {
    tokio::time::timeout(Duration::from_secs(20), job.finished())
        .await
        .expect("the job finishes");
}

#[tokio::test]
async fn a_panicking_solve_fails_the_job_and_the_pool_carries_on() {
    let jobs = Jobs::start(settings(panicking));
    let job = jobs.submit(tiny(), Options::default()).unwrap();
    wait(&job).await;
    assert_eq!(job.status(), JobStatus::Failed);
    assert!(job.view().error.unwrap().contains("boom"));
    let again = jobs.submit(tiny(), Options::default()).unwrap();
    wait(&again).await;
    assert_eq!(again.status(), JobStatus::Failed, "the worker survived");
    jobs.abort();
}

#[tokio::test]
async fn a_cancelled_queued_job_never_starts() {
    let jobs = Jobs::start(settings(until_stopped));
    let first = jobs.submit(tiny(), Options::default()).unwrap();
    while first.status() == JobStatus::Queued {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let second = jobs.submit(tiny(), Options::default()).unwrap();
    jobs.cancel(&second);
    assert_eq!(second.status(), JobStatus::Cancelled);
    assert_eq!(jobs.queue_depth(), 0);
    jobs.cancel(&first);
    wait(&first).await;
    assert_eq!(first.status(), JobStatus::Cancelled);
    assert!(first.solution().is_some(), "a cancelled run keeps its best");
    assert!(second.view().started_at.is_none());
    assert!(second.solution().is_none());
    jobs.abort();
}

#[tokio::test]
async fn the_queue_refuses_beyond_its_capacity() {
    let jobs = Jobs::start(Settings {
        queue_capacity: 1,
        ..settings(until_stopped)
    });
    let first = jobs.submit(tiny(), Options::default()).unwrap();
    while first.status() == JobStatus::Queued {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    jobs.submit(tiny(), Options::default()).unwrap();
    assert_eq!(
        jobs.submit(tiny(), Options::default()).unwrap_err(),
        SubmitError::QueueFull
    );
    jobs.shutdown(Duration::ZERO).await;
    assert_eq!(first.status(), JobStatus::Cancelled);
}

#[test]
fn time_limits_default_and_are_capped() {
    let s = Settings {
        default_time_limit: Duration::from_secs(30),
        max_time_limit: Duration::from_secs(60),
        ..Settings::default()
    };
    assert_eq!(s.time_limit(None), Duration::from_secs(30));
    assert_eq!(
        s.time_limit(Some(Duration::from_secs(5))),
        Duration::from_secs(5)
    );
    assert_eq!(
        s.time_limit(Some(Duration::from_secs(500))),
        Duration::from_secs(60)
    );
}

#[tokio::test]
async fn events_replay_after_an_id_and_end_with_done() {
    let jobs = Jobs::start(settings(mtsp_solver::solve));
    let job = jobs.submit(tiny(), Options::default()).unwrap();
    wait(&job).await;
    let all = job.events_after(Some(0));
    assert!(!all.progress.is_empty());
    let ids: Vec<u64> = all.progress.iter().map(|(id, _)| *id).collect();
    assert!(ids.windows(2).all(|w| w[0] < w[1]));
    let (done_id, view) = all.done.unwrap();
    assert!(done_id > *ids.last().unwrap());
    assert_eq!(view.status, JobStatus::Succeeded);
    assert_eq!(
        job.events_after(None).progress.len(),
        1,
        "late: the latest only"
    );
    jobs.abort();
}

/// Reports 3000 passes, then solves.
fn chatty(p: &Problem, o: &Options, obs: &mut dyn Observer, stop: &StopSignal) -> Solution {
    for pass in 0..3000 {
        obs.report(&mtsp_solver::Progress {
            phase: mtsp_solver::Phase::Search,
            pass,
            max_cost: 3000.0 - pass as f64,
            total_cost: 9000.0,
            moves_accepted: pass.into(),
            elapsed: Duration::from_millis(pass.into()),
            gap: None,
        });
    }
    mtsp_solver::solve(p, o, obs, stop)
}

#[tokio::test]
async fn the_curve_keeps_every_report_then_thins_keeping_the_start_and_the_latest() {
    let jobs = Jobs::start(settings(mtsp_solver::solve));
    let job = jobs.submit(tiny(), Options::default()).unwrap();
    wait(&job).await;
    let replayed: Vec<ProgressDto> = job
        .events_after(Some(0))
        .progress
        .into_iter()
        .map(|(_, p)| p)
        .collect();
    assert_eq!(job.curve(), replayed, "a short run: every report");

    let jobs = Jobs::start(settings(chatty));
    let job = jobs.submit(tiny(), Options::default()).unwrap();
    wait(&job).await;
    let curve = job.curve();
    assert!(curve.len() <= 1024 && curve.len() > 512, "{}", curve.len());
    assert_eq!(curve[0].pass, 0, "the start is kept");
    assert_eq!(
        curve[1].pass,
        curve[2].pass - curve[1].pass,
        "the oldest points thinned alike"
    );
    assert_eq!(
        curve.last(),
        job.events_after(Some(0)).progress.last().map(|(_, p)| p),
        "and the latest"
    );
    jobs.abort();
}
