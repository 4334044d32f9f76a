//! The store's conformance suite: every test runs on SQLite in memory, and on PostgreSQL too
//! when `MTSP_TEST_DATABASE_URL` is set (each test in a database of its own, dropped after).

use std::time::Duration;

use super::*;

const LEASE: Duration = Duration::from_secs(10);
const TTL: Duration = Duration::from_secs(3600);

/// A database made for one test, dropped with it.
pub(crate) struct Scratch {
    admin: Option<(String, String)>,
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let Some((url, name)) = self.admin.take() else {
            return;
        };
        // Drop runs outside any runtime: a small one of its own does the DROP.
        let _ = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("a runtime");
            rt.block_on(async {
                if let Ok(pool) = PgPool::connect(&url).await {
                    let sql = format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)");
                    let _ = sqlx::query(AssertSqlSafe(sql)).execute(&pool).await;
                    pool.close().await;
                }
            });
        })
        .join();
    }
}

/// A fresh PostgreSQL database on the server `MTSP_TEST_DATABASE_URL` names, or `None` when
/// it names none.
pub(crate) async fn scratch_postgres() -> Option<(String, Scratch)> {
    let url = std::env::var("MTSP_TEST_DATABASE_URL")
        .ok()
        .filter(|u| !u.is_empty())?;
    let name = format!("mtsp_test_{}", uuid::Uuid::new_v4().simple());
    let pool = PgPool::connect(&url)
        .await
        .expect("MTSP_TEST_DATABASE_URL names a server that answers");
    sqlx::query(AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&pool)
        .await
        .expect("create a scratch database");
    pool.close().await;
    let base = url.rsplit_once('/').map_or(url.as_str(), |(b, _)| b);
    let scratch_url = format!("{base}/{name}");
    Some((
        scratch_url,
        Scratch {
            admin: Some((url.clone(), name)),
        },
    ))
}

/// Every engine this machine offers, each with a fresh store.
async fn engines() -> Vec<(Store, Scratch)> {
    let mut out = vec![(
        Store::open("sqlite::memory:", LEASE).await.unwrap(),
        Scratch { admin: None },
    )];
    if let Some((url, scratch)) = scratch_postgres().await {
        out.push((Store::open(&url, LEASE).await.unwrap(), scratch));
    }
    out
}

fn new_job<'a>(owner: &'a Owner, body: &'a [u8], key: Option<&'a str>) -> NewJob<'a> {
    NewJob {
        id: JobId::random(),
        owner,
        body,
        agents: 2,
        tasks: 10,
        mem_bytes: 1000,
        idempotency_key: key,
        request_sha256: format!(
            "{:x}",
            body.len() * 31 + body.first().copied().unwrap_or(0) as usize
        ),
        queue_capacity: 64,
        owner_max_active: 0,
        ttl: TTL,
        parent: None,
    }
}

async fn created(store: &Store, owner: &Owner, body: &[u8]) -> JobView {
    match store.submit(new_job(owner, body, None)).await.unwrap() {
        Submitted::Created(v) => v,
        other => panic!("{other:?}"),
    }
}

#[tokio::test]
async fn a_job_is_stored_with_its_input_and_only_its_owner_sees_it() {
    for (store, _db) in engines().await {
        let (a, b) = (Owner::named("a"), Owner::named("b"));
        let job = created(&store, &a, b"{\"x\":1}").await;
        assert_eq!(job.status, JobStatus::Queued);
        assert_eq!(job.attempts, 0);
        assert_eq!(store.get(&a, job.id, TTL).await.unwrap(), Some(job.clone()));
        assert_eq!(store.get(&b, job.id, TTL).await.unwrap(), None);
        assert_eq!(store.input(job.id).await.unwrap().unwrap(), b"{\"x\":1}");
        assert_eq!(store.list(&b, None, 10, TTL).await.unwrap().0, vec![]);
        assert_eq!(store.cancel(&b, job.id).await.unwrap(), None);
        assert!(!store.delete(&b, job.id).await.unwrap());
        assert_eq!(store.list(&a, None, 10, TTL).await.unwrap().0, vec![job]);
    }
}

#[tokio::test]
async fn the_list_pages_newest_first() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let mut ids = Vec::new();
        for i in 0..5u8 {
            ids.push(created(&store, &o, &[i]).await.id);
        }
        let (first, next) = store.list(&o, None, 2, TTL).await.unwrap();
        assert_eq!(
            first.iter().map(|j| j.id).collect::<Vec<_>>(),
            vec![ids[4], ids[3]]
        );
        let (second, next) = store.list(&o, next, 2, TTL).await.unwrap();
        assert_eq!(
            second.iter().map(|j| j.id).collect::<Vec<_>>(),
            vec![ids[2], ids[1]]
        );
        let (last, next) = store.list(&o, next, 2, TTL).await.unwrap();
        assert_eq!(last.iter().map(|j| j.id).collect::<Vec<_>>(), vec![ids[0]]);
        assert_eq!(next, None);
    }
}

#[tokio::test]
async fn an_idempotency_key_replays_its_job_and_refuses_another_body() {
    for (store, _db) in engines().await {
        let (a, b) = (Owner::named("a"), Owner::named("b"));
        let first = match store.submit(new_job(&a, b"one", Some("k1"))).await.unwrap() {
            Submitted::Created(v) => v,
            other => panic!("{other:?}"),
        };
        match store.submit(new_job(&a, b"one", Some("k1"))).await.unwrap() {
            Submitted::Replayed(v) => assert_eq!(v.id, first.id),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            store.submit(new_job(&a, b"two", Some("k1"))).await.unwrap(),
            Submitted::KeyReused
        ));
        // Keys are per owner.
        assert!(matches!(
            store.submit(new_job(&b, b"one", Some("k1"))).await.unwrap(),
            Submitted::Created(_)
        ));
        assert_eq!(store.list(&a, None, 10, TTL).await.unwrap().0.len(), 1);
    }
}

#[tokio::test]
async fn concurrent_retries_with_one_key_make_one_job() {
    for (store, _db) in engines().await {
        let owner = Owner::anonymous();
        let mut tasks = Vec::new();
        for _ in 0..8 {
            let (store, owner) = (store.clone(), owner.clone());
            tasks.push(tokio::spawn(async move {
                match store
                    .submit(new_job(&owner, b"same", Some("once")))
                    .await
                    .unwrap()
                {
                    Submitted::Created(v) | Submitted::Replayed(v) => v.id,
                    other => panic!("{other:?}"),
                }
            }));
        }
        let mut ids = Vec::new();
        for t in tasks {
            ids.push(t.await.unwrap());
        }
        ids.dedup();
        assert_eq!(ids.len(), 1, "{ids:?}");
        assert_eq!(store.list(&owner, None, 10, TTL).await.unwrap().0.len(), 1);
    }
}

#[tokio::test]
async fn capacities_refuse_but_never_a_retry() {
    for (store, _db) in engines().await {
        let o = Owner::named("o");
        let capped = |body: &'static [u8], key| NewJob {
            queue_capacity: 1,
            ..new_job(&o, body, key)
        };
        assert!(matches!(
            store.submit(capped(b"1", Some("k"))).await.unwrap(),
            Submitted::Created(_)
        ));
        assert!(matches!(
            store.submit(capped(b"2", None)).await.unwrap(),
            Submitted::QueueFull
        ));
        assert!(matches!(
            store.submit(capped(b"1", Some("k"))).await.unwrap(),
            Submitted::Replayed(_)
        ));
        let per_owner = NewJob {
            owner_max_active: 1,
            ..new_job(&o, b"3", None)
        };
        assert!(matches!(
            store.submit(per_owner).await.unwrap(),
            Submitted::OwnerFull
        ));
        let other = Owner::named("p");
        let theirs = NewJob {
            owner_max_active: 1,
            ..new_job(&other, b"3", None)
        };
        assert!(matches!(
            store.submit(theirs).await.unwrap(),
            Submitted::Created(_)
        ));
    }
}

#[tokio::test]
async fn concurrent_claimers_never_share_a_job() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        for i in 0..20u8 {
            created(&store, &o, &[i]).await;
        }
        let mut tasks = Vec::new();
        for _ in 0..16 {
            let store = store.clone();
            tasks.push(tokio::spawn(async move {
                let mut mine = Vec::new();
                while let Some(c) = store.claim(None).await.unwrap() {
                    mine.push(c.lease.id);
                }
                mine
            }));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.extend(t.await.unwrap());
        }
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!((n, all.len()), (20, 20));
    }
}

#[tokio::test]
async fn a_claim_is_first_in_first_out_and_waits_when_the_oldest_does_not_fit() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let big = match store
            .submit(NewJob {
                mem_bytes: 5000,
                ..new_job(&o, b"big", None)
            })
            .await
            .unwrap()
        {
            Submitted::Created(v) => v,
            other => panic!("{other:?}"),
        };
        let small = created(&store, &o, b"small").await;
        assert!(
            store.claim(Some(4000)).await.unwrap().is_none(),
            "the oldest does not fit"
        );
        let c = store.claim(Some(5000)).await.unwrap().unwrap();
        assert_eq!(c.lease.id, big.id);
        assert_eq!(c.body, b"big");
        assert_eq!(c.lease.attempt, 1);
        assert_eq!(store.claim(None).await.unwrap().unwrap().lease.id, small.id);
    }
}

#[tokio::test]
async fn a_run_flushes_events_and_finishes_and_a_stream_reads_them() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let job = created(&store, &o, b"p").await;
        let c = store.claim(None).await.unwrap().unwrap();
        let batch = Batch {
            events: vec![(1, "{\"pass\":0}".into()), (2, "{\"pass\":1}".into())],
            plan: Some((1, "{\"routes\":[]}".into())),
        };
        assert!(!store.flush(&c.lease, &batch).await.unwrap());
        let tail = store.events_after(job.id, Some(0), 0).await.unwrap();
        assert_eq!(
            tail.progress.iter().map(|(s, _)| *s).collect::<Vec<_>>(),
            vec![1, 2]
        );
        assert_eq!(tail.plan.as_ref().map(|(n, _)| *n), Some(1));
        assert!(tail.done.is_none());
        let late = store.events_after(job.id, None, 1).await.unwrap();
        assert_eq!(
            late.progress,
            vec![(2, "{\"pass\":1}".to_string())],
            "the newest only"
        );
        assert!(late.plan.is_none(), "the plan was seen");
        let view = store.get(&o, job.id, TTL).await.unwrap().unwrap();
        assert_eq!((view.status, view.attempts), (JobStatus::Running, 1));

        let end = End {
            status: JobStatus::Succeeded,
            error: None,
            solution: Some(Ranked {
                max_cost: 3.0,
                total_cost: 5.0,
                json: "{\"max_cost\":3}".into(),
            }),
            curve: "[]".into(),
        };
        assert_eq!(
            store.finish(&c.lease, &end).await.unwrap(),
            JobStatus::Succeeded
        );
        assert_eq!(
            store.solution(job.id).await.unwrap().unwrap(),
            "{\"max_cost\":3}"
        );
        let tail = store.events_after(job.id, Some(2), 1).await.unwrap();
        let (done_id, done) = tail.done.unwrap();
        assert_eq!(done_id, 3);
        assert_eq!(done.status, JobStatus::Succeeded);
        assert!(done.finished_at.is_some());
    }
}

#[tokio::test]
async fn a_cancel_stops_a_queued_job_at_once_and_flags_a_running_one() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let running = created(&store, &o, b"r").await;
        let queued = created(&store, &o, b"q").await;
        let c = store.claim(None).await.unwrap().unwrap();
        assert_eq!(c.lease.id, running.id);
        assert_eq!(
            store.cancel(&o, queued.id).await.unwrap(),
            Some(JobStatus::Cancelled)
        );
        assert_eq!(
            store.cancel(&o, running.id).await.unwrap(),
            Some(JobStatus::Running)
        );
        assert!(
            store.flush(&c.lease, &Batch::default()).await.unwrap(),
            "the run sees it"
        );
        let end = End {
            status: JobStatus::Succeeded,
            error: None,
            solution: None,
            curve: "[]".into(),
        };
        assert_eq!(
            store.finish(&c.lease, &end).await.unwrap(),
            JobStatus::Cancelled
        );
        assert!(
            store.claim(None).await.unwrap().is_none(),
            "the cancelled one never runs"
        );
    }
}

#[tokio::test]
async fn a_lost_run_is_fenced_and_the_third_loss_fails_the_job() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let job = created(&store, &o, b"p").await;
        let mut old = store.claim(None).await.unwrap().unwrap().lease;
        for loss in 1..=MAX_CRASHES {
            lapse(&store).await;
            let taken = store.reclaim().await.unwrap();
            let expect = if loss < MAX_CRASHES {
                JobStatus::Queued
            } else {
                JobStatus::Failed
            };
            assert_eq!(taken, vec![(job.id, expect)]);
            assert!(matches!(
                store.flush(&old, &Batch::default()).await,
                Err(Fault::Fenced)
            ));
            if loss < MAX_CRASHES {
                // The backoff: a second-loss job waits a second before it may run again.
                let c = loop {
                    if let Some(c) = store.claim(None).await.unwrap() {
                        break c;
                    }
                    tokio::time::sleep(Duration::from_millis(50)).await;
                };
                assert_eq!(c.lease.attempt, loss + 1);
                old = c.lease;
            }
        }
        let view = store.get(&o, job.id, TTL).await.unwrap().unwrap();
        assert_eq!(view.status, JobStatus::Failed);
        assert!(view.error.unwrap().contains("lost its worker 3 times"));
    }
}

/// Makes every lease lapse now, as a dead replica's would.
async fn lapse(store: &Store) {
    with_pool!(&store.db, p => {
        sqlx::query("UPDATE jobs SET lease_expires_at = 0 WHERE status = 'running'")
            .execute(p)
            .await
            .unwrap();
    })
}

#[tokio::test]
async fn a_hand_back_requeues_without_a_loss_and_keeps_the_better_plan() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let job = created(&store, &o, b"p").await;
        let c = store.claim(None).await.unwrap().unwrap();
        let checkpoint = Ranked {
            max_cost: 2.0,
            total_cost: 4.0,
            json: "\"checkpoint\"".into(),
        };
        assert_eq!(
            store.hand_back(&c.lease, Some(&checkpoint)).await.unwrap(),
            JobStatus::Queued
        );
        assert_eq!(
            store.solution(job.id).await.unwrap(),
            None,
            "a checkpoint is not final"
        );
        let again = store.claim(None).await.unwrap().unwrap();
        assert_eq!(again.lease.attempt, 2);
        let worse = End {
            status: JobStatus::Succeeded,
            error: None,
            solution: Some(Ranked {
                max_cost: 2.5,
                total_cost: 3.0,
                json: "\"worse\"".into(),
            }),
            curve: "[]".into(),
        };
        store.finish(&again.lease, &worse).await.unwrap();
        assert_eq!(
            store.solution(job.id).await.unwrap().unwrap(),
            "\"checkpoint\""
        );
        // A hand-back is no loss: reclaim finds nothing, crashes stay 0.
        assert!(store.reclaim().await.unwrap().is_empty());
    }
}

#[tokio::test]
async fn a_delete_removes_everything_and_fences_the_run() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let job = created(&store, &o, b"p").await;
        let c = store.claim(None).await.unwrap().unwrap();
        let batch = Batch {
            events: vec![(1, "{}".into())],
            plan: None,
        };
        store.flush(&c.lease, &batch).await.unwrap();
        assert!(store.delete(&o, job.id).await.unwrap());
        assert!(matches!(
            store.flush(&c.lease, &batch).await,
            Err(Fault::Fenced)
        ));
        assert!(store.input(job.id).await.unwrap().is_none(), "cascaded");
        assert!(store.events_after(job.id, Some(0), 0).await.unwrap().gone);
    }
}

#[tokio::test]
async fn the_sweep_deletes_expired_jobs_only() {
    for (store, _db) in engines().await {
        let o = Owner::anonymous();
        let done = created(&store, &o, b"d").await;
        let kept = created(&store, &o, b"k").await;
        store.cancel(&o, done.id).await.unwrap();
        tokio::time::sleep(Duration::from_millis(20)).await;
        let ttl = Duration::from_millis(10);
        assert_eq!(
            store.get(&o, done.id, ttl).await.unwrap(),
            None,
            "expired reads as gone"
        );
        assert_eq!(store.sweep(ttl).await.unwrap(), 1);
        assert!(store.input(done.id).await.unwrap().is_none());
        assert!(store.get(&o, kept.id, ttl).await.unwrap().is_some());
    }
}

#[tokio::test]
async fn a_second_server_on_one_sqlite_file_is_refused_and_the_file_keeps_its_jobs() {
    let dir = std::env::temp_dir().join(format!("mtsp-store-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&dir).unwrap();
    let url = format!("sqlite:{}", dir.join("jobs.db").display());
    let o = Owner::anonymous();
    let id = {
        let store = Store::open(&url, LEASE).await.unwrap();
        assert!(store.is_durable());
        match Store::open(&url, LEASE).await {
            Err(StoreError::Setup(m)) => assert!(m.contains("in use"), "{m}"),
            other => panic!("{:?}", other.err()),
        }
        let id = created(&store, &o, b"kept").await.id;
        store.claim(None).await.unwrap().unwrap();
        store.close().await;
        id
    };
    let store = Store::open(&url, LEASE).await.unwrap();
    assert_eq!(
        store.reclaim().await.unwrap(),
        vec![(id, JobStatus::Queued)]
    );
    assert_eq!(store.claim(None).await.unwrap().unwrap().lease.attempt, 2);
    store.close().await;
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A client that gives up drops its handler and the store call with it. An in-memory database
/// lives only in its one connection, so no cancellation may ever close that connection: this
/// drops thousands of reads after each number of polls they can be caught at, and then reads
/// the job back.
#[tokio::test]
async fn store_calls_cancelled_part_way_leave_an_in_memory_store_whole() {
    use std::future::Future;
    use std::task::Poll;
    let store = Store::open("sqlite::memory:", LEASE).await.unwrap();
    let o = Owner::named("o");
    let job = created(&store, &o, b"kept").await;
    let mut cancelled = 0;
    for i in 0..2000 {
        let mut call = std::pin::pin!(store.get(&o, job.id, TTL));
        let mut polls = 0;
        let finished = std::future::poll_fn(|cx| {
            polls += 1;
            match call.as_mut().poll(cx) {
                Poll::Ready(_) => Poll::Ready(true),
                Poll::Pending if polls > i % 8 => Poll::Ready(false),
                Poll::Pending => {
                    cx.waker().wake_by_ref();
                    Poll::Pending
                }
            }
        })
        .await;
        if !finished {
            cancelled += 1;
        }
        tokio::task::yield_now().await;
    }
    assert!(
        cancelled > 0,
        "no call was cancelled: the test tested nothing"
    );
    assert_eq!(store.get(&o, job.id, TTL).await.unwrap(), Some(job));
}
