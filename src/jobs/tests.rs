use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::*;
use crate::auth::Owner;
use crate::instances::generate::{generate, Layout};
use crate::wire::{ProblemDto, SolutionDto};
use mtsp_solver::StopSignal;

fn tiny() -> Problem {
    generate(Layout::Uniform, 2, 10, 100.0, 7)
}

fn body(p: &Problem) -> Vec<u8> {
    serde_json::to_vec(&ProblemDto::from_problem(p, None)).unwrap()
}

fn settings(solve: SolveFn) -> Settings {
    Settings {
        workers: 1,
        queue_capacity: 4,
        poll: Duration::from_millis(20),
        solve,
        ..Settings::default()
    }
}

async fn start(settings: Settings) -> Jobs {
    let store = Store::open("sqlite::memory:", Duration::from_secs(10))
        .await
        .unwrap();
    Jobs::start(settings, store).await.unwrap()
}

async fn submit(jobs: &Jobs) -> Result<JobView, SubmitError> {
    let p = tiny();
    match jobs
        .submit(&Owner::anonymous(), &body(&p), &body(&p), &p, None, None)
        .await?
    {
        Submission::Created(v) => Ok(v),
        Submission::Replayed(v) => panic!("a replay of {v:?}"),
    }
}

async fn wait(jobs: &Jobs, id: JobId, until: impl Fn(JobStatus) -> bool) -> JobView {
    for _ in 0..2000 {
        let v = jobs.get(&Owner::anonymous(), id).await.unwrap().unwrap();
        if until(v.status) {
            return v;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("job {id} never got there");
}

fn panicking(_: &Problem, _: &Options, _: &mut dyn Observer, _: &StopSignal) -> Solution {
    panic!("boom")
}

/// Runs until stopped.
fn until_stopped(p: &Problem, o: &Options, obs: &mut dyn Observer, stop: &StopSignal) -> Solution {
    while !stop.is_stopped() {
        std::thread::sleep(Duration::from_millis(5));
    }
    mtsp_solver::solve(p, o, obs, &StopSignal::new())
}

#[tokio::test]
async fn a_panicking_solve_fails_the_job_and_the_workers_carry_on() {
    let jobs = start(settings(panicking)).await;
    let job = submit(&jobs).await.unwrap();
    let v = wait(&jobs, job.id, JobStatus::is_final).await;
    assert_eq!(v.status, JobStatus::Failed);
    assert!(v.error.unwrap().contains("boom"));
    let again = submit(&jobs).await.unwrap();
    let v = wait(&jobs, again.id, JobStatus::is_final).await;
    assert_eq!(v.status, JobStatus::Failed, "the worker survived");
    jobs.abort();
}

#[tokio::test]
async fn a_job_runs_from_the_store_and_its_solution_and_events_are_stored() {
    let jobs = start(settings(mtsp_solver::solve)).await;
    let job = submit(&jobs).await.unwrap();
    let v = wait(&jobs, job.id, JobStatus::is_final).await;
    assert_eq!((v.status, v.attempts), (JobStatus::Succeeded, 1));
    let solution: SolutionDto =
        serde_json::from_str(&jobs.store().solution(job.id).await.unwrap().unwrap()).unwrap();
    assert_eq!(solution.routes.len(), 2);
    let tail = jobs.store().events_after(job.id, Some(0), 0).await.unwrap();
    let ids: Vec<i64> = tail.progress.iter().map(|(id, _)| *id).collect();
    assert!(
        !ids.is_empty() && ids.windows(2).all(|w| w[0] < w[1]),
        "{ids:?}"
    );
    assert!(tail.plan.is_some());
    let (done, view) = tail.done.unwrap();
    assert_eq!(done, ids.last().unwrap() + 1);
    assert_eq!(view.status, JobStatus::Succeeded);
    let curve = jobs.store().curve(job.id).await.unwrap();
    assert_eq!(
        curve.len(),
        ids.len(),
        "a short run: every report on the curve"
    );
    jobs.abort();
}

/// Set once `noted_until_stopped` has begun: a job is `running` in the store as soon as it is
/// claimed, before a worker has started its solve, and a cancel in between rightly leaves no
/// plan (nothing ran), so a test of what a cancelled run keeps waits for this.
static SOLVING: AtomicBool = AtomicBool::new(false);

fn noted_until_stopped(
    p: &Problem,
    o: &Options,
    obs: &mut dyn Observer,
    stop: &StopSignal,
) -> Solution {
    SOLVING.store(true, Ordering::SeqCst);
    until_stopped(p, o, obs, stop)
}

#[tokio::test]
async fn a_cancelled_queued_job_never_starts_and_a_running_one_keeps_its_best() {
    let jobs = start(settings(noted_until_stopped)).await;
    let o = Owner::anonymous();
    let first = submit(&jobs).await.unwrap();
    wait(&jobs, first.id, |s| s == JobStatus::Running).await;
    for _ in 0..2000 {
        if SOLVING.load(Ordering::SeqCst) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(
        SOLVING.load(Ordering::SeqCst),
        "the first job's solve began"
    );
    let second = submit(&jobs).await.unwrap();
    jobs.cancel(&o, second.id).await.unwrap().unwrap();
    let v = jobs.get(&o, second.id).await.unwrap().unwrap();
    assert_eq!(v.status, JobStatus::Cancelled);
    assert!(v.started_at.is_none());
    jobs.cancel(&o, first.id).await.unwrap().unwrap();
    let v = wait(&jobs, first.id, JobStatus::is_final).await;
    assert_eq!(v.status, JobStatus::Cancelled);
    // The job is cancelled in the store at once; its run writes its best when it has stopped,
    // which on a loaded box can come a little later.
    let mut kept = false;
    for _ in 0..2000 {
        kept = jobs.store().solution(first.id).await.unwrap().is_some();
        if kept {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(kept, "a cancelled run keeps its best");
    assert!(jobs.store().solution(second.id).await.unwrap().is_none());
    jobs.abort();
}

#[tokio::test]
async fn the_queue_refuses_beyond_its_capacity() {
    let jobs = start(Settings {
        queue_capacity: 1,
        ..settings(until_stopped)
    })
    .await;
    let first = submit(&jobs).await.unwrap();
    wait(&jobs, first.id, |s| s == JobStatus::Running).await;
    submit(&jobs).await.unwrap();
    assert!(matches!(submit(&jobs).await, Err(SubmitError::QueueFull)));
    jobs.shutdown(Duration::ZERO).await;
    let v = jobs
        .get(&Owner::anonymous(), first.id)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        v.status,
        JobStatus::Cancelled,
        "an in-memory store cancels at shutdown"
    );
}

#[tokio::test]
async fn the_memory_budget_holds_a_second_job_in_the_store_until_the_first_ends() {
    let jobs = start(Settings {
        workers: 2,
        memory_budget: 1,
        ..settings(until_stopped)
    })
    .await;
    let o = Owner::anonymous();
    let first = submit(&jobs).await.unwrap();
    wait(&jobs, first.id, |s| s == JobStatus::Running).await;
    let second = submit(&jobs).await.unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let v = jobs.get(&o, second.id).await.unwrap().unwrap();
    assert_eq!(
        v.status,
        JobStatus::Queued,
        "a free worker, but no memory left"
    );
    jobs.cancel(&o, first.id).await.unwrap();
    wait(&jobs, second.id, |s| s == JobStatus::Running).await;
    jobs.abort();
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

#[test]
fn the_curve_keeps_every_report_then_thins_keeping_the_start_and_the_latest() {
    let job = Job::new(JobId::random(), 2, 10, 0, 0);
    for pass in 0..3000u32 {
        job.report(ProgressDto::from(&mtsp_solver::Progress {
            phase: mtsp_solver::Phase::Search,
            pass,
            max_cost: 3000.0 - f64::from(pass),
            total_cost: 9000.0,
            moves_accepted: pass.into(),
            elapsed: Duration::from_millis(pass.into()),
            gap: None,
        }));
    }
    let curve = job.curve();
    assert!(curve.len() <= 1024 && curve.len() > 512, "{}", curve.len());
    assert_eq!(curve[0].pass, 0, "the start is kept");
    assert_eq!(
        curve[1].pass,
        curve[2].pass - curve[1].pass,
        "the oldest points thinned alike"
    );
    assert_eq!(curve.last().unwrap().pass, 2999, "and the latest");
}

#[test]
fn a_run_s_events_follow_those_of_the_former_run() {
    let job = Job::new(JobId::random(), 2, 10, 41, 7);
    job.report(ProgressDto::from(&mtsp_solver::Progress {
        phase: mtsp_solver::Phase::Search,
        pass: 0,
        max_cost: 1.0,
        total_cost: 1.0,
        moves_accepted: 0,
        elapsed: Duration::ZERO,
        gap: None,
    }));
    let p = job.pending(41, 7);
    assert_eq!(
        p.progress.iter().map(|(id, _)| *id).collect::<Vec<_>>(),
        vec![42]
    );
    assert!(p.plan.is_none(), "no plan of this run yet");
}
