//! The page in a real browser: headless Chromium, driven over WebDriver by chromedriver, uses
//! `GET /` of the real server as a person would (generate, submit, wait for the end, look at
//! the map, watch the routes of a running job, cancel a long job, provoke an error, draw a
//! fleet's starts, ends, open routes and left-out tasks) and leaves screenshots in
//! `<target dir>/artifacts/page.png` and `page-fleet.png`. The browser's log (read from chromedriver)
//! must hold no error but the refusals the test provokes.
//!
//! Without chromedriver the test says why and passes, except under CI (`CI` set), where a
//! missing browser must fail rather than hide.

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{json, Value};

use crate::helpers::*;

/// Chromium's flags for a machine without a display, sandbox or outside network: the
/// background-networking ones keep it from dialling out (which the closed network refuses).
const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1400,1000",
];

/// The first of `names` found on the PATH.
fn find_program(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| names.iter().map(move |n| dir.join(n)))
        .find(|p| p.is_file())
}

/// chromedriver and a fresh profile directory, both gone when this is dropped.
struct Driver {
    child: Child,
    port: u16,
    profile: PathBuf,
}

impl Driver {
    fn start(program: &Path) -> Driver {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let profile =
            std::env::temp_dir().join(format!("mtsp-browser-{}-{}", std::process::id(), port));
        std::fs::create_dir_all(&profile).expect("a profile directory");
        let child = Command::new(program)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let started = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "chromedriver never listened"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Driver {
            child,
            port,
            profile,
        }
    }

    async fn browser(&self) -> Client {
        let mut args: Vec<String> = CHROMIUM_FLAGS.iter().map(|s| s.to_string()).collect();
        args.push(format!("--user-data-dir={}", self.profile.display()));
        let mut options = json!({ "args": args });
        if let Some(chromium) = find_program(&["chromium", "chromium-browser"]) {
            options["binary"] = json!(chromium);
        }
        let mut caps = serde_json::Map::new();
        caps.insert("goog:chromeOptions".into(), options);
        caps.insert("goog:loggingPrefs".into(), json!({"browser": "ALL"}));
        ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
            .capabilities(caps)
            .connect(&format!("http://127.0.0.1:{}", self.port))
            .await
            .expect("a browser session")
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// The browser log's `SEVERE` entries since the last look (console errors, failed loads), read
/// from chromedriver's log endpoint, which fantoccini does not wrap.
async fn severe_log(driver: &Driver, browser: &Client) -> Vec<String> {
    let session = browser.session_id().await.unwrap().expect("a session");
    let url = format!("http://127.0.0.1:{}/session/{session}/se/log", driver.port);
    let res = reqwest::Client::new()
        .post(url)
        .json(&json!({"type": "browser"}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200, "the browser log is readable");
    let log: Value = res.json().await.unwrap();
    log["value"]
        .as_array()
        .expect("log entries")
        .iter()
        .filter(|e| e["level"] == "SEVERE")
        .map(|e| e["message"].as_str().unwrap_or_default().to_string())
        .collect()
}

async fn count(browser: &Client, css: &str) -> usize {
    browser.find_all(Locator::Css(css)).await.unwrap().len()
}

async fn click(browser: &Client, id: &str) {
    browser
        .find(Locator::Id(id))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

async fn type_into(browser: &Client, css: &str, text: &str) {
    let input = browser.find(Locator::Css(css)).await.unwrap();
    input.clear().await.unwrap();
    input.send_keys(text).await.unwrap();
}

/// Fills in the generator's form, generates a problem and submits it.
async fn submit_generated(browser: &Client, agents: &str, tasks: &str, time_limit: &str) {
    type_into(browser, "#agents", agents).await;
    type_into(browser, "#tasks", tasks).await;
    type_into(browser, "#time-limit", time_limit).await;
    click(browser, "generate").await;
    click(browser, "submit").await;
}

/// One browser at a time: two would share the two cores with the solves they watch.
static ONE_BROWSER: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// chromedriver, or `None` (and why, on standard error) when there is none outside CI.
fn chromedriver() -> Option<PathBuf> {
    let found = find_program(&["chromedriver"]);
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the browser test, but there is no chromedriver on the PATH \
             (apt-get install chromium chromium-driver)"
        );
        eprintln!(
            "skipped: no chromedriver on the PATH (apt-get install chromium chromium-driver)"
        );
    }
    found
}

#[tokio::test]
async fn the_page_solves_a_generated_problem_and_shows_its_routes() {
    let Some(program) = chromedriver() else {
        return;
    };
    let _one = ONE_BROWSER.lock().await;
    let app = spawn_app().await;
    let driver = Driver::start(&program);
    let browser = driver.browser().await;
    browser.goto(&app.url("/")).await.unwrap();

    submit_generated(&browser, "6", "90", "0.5").await;
    browser
        .wait()
        .at_most(Duration::from_secs(60))
        .for_element(Locator::Css("#map[data-state='solved']"))
        .await
        .expect("the map shows the solution");
    let status = browser.find(Locator::Id("status")).await.unwrap();
    assert_eq!(
        status.attr("data-state").await.unwrap().as_deref(),
        Some("succeeded")
    );

    let href = browser
        .find(Locator::Id("download-json"))
        .await
        .unwrap()
        .attr("href")
        .await
        .unwrap()
        .expect("a download link");
    let id = href
        .trim_start_matches("/v1/jobs/")
        .trim_end_matches("/solution")
        .to_string();
    let solution = app.solution(&id).await;
    let busy = solution
        .routes
        .iter()
        .filter(|r| !r.tasks.is_empty())
        .count();
    assert!(busy > 0);
    let gap = format!("gap {:.2}%", 100.0 * solution.gap.expect("a bound"));
    let lines: Value = browser
        .execute(
            "return [document.getElementById('map-caption').textContent,
                     document.getElementById('progress').textContent];",
            vec![],
        )
        .await
        .unwrap();
    assert!(
        lines[0].as_str().unwrap().contains(&gap),
        "the caption states the {gap}: {lines}"
    );
    assert!(
        lines[1].as_str().unwrap().contains("gap "),
        "so does the progress line: {lines}"
    );
    assert_eq!(count(&browser, "#map path[data-route]").await, busy);
    assert_eq!(count(&browser, "#map circle[data-task]").await, 90);
    assert_eq!(count(&browser, "#map path[data-depot]").await, 6);
    let reports = app.events(&id, Some(0)).await.progress.len();
    assert_eq!(
        count(&browser, "#chart circle[data-point]").await,
        2 * reports,
        "the chart has every report, in both panels"
    );
    let geojson = browser
        .find(Locator::Id("download-geojson"))
        .await
        .unwrap()
        .attr("href")
        .await
        .unwrap();
    assert_eq!(
        geojson.as_deref(),
        Some(format!("/v1/jobs/{id}/solution?format=geojson").as_str())
    );

    let png = browser.screenshot().await.unwrap();
    let artifacts = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap()
        .join("artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    std::fs::write(artifacts.join("page.png"), png).unwrap();

    // A job of four seconds: its routes are on the map while it still runs. Status and map are
    // read in one script, so the job cannot end between the two looks.
    submit_generated(&browser, "8", "300", "4").await;
    let started = Instant::now();
    let (status, routes) = loop {
        let seen: Value = browser
            .execute(
                "const map = document.getElementById('map');
                 return [document.getElementById('status').dataset.state, map.dataset.state,
                         map.querySelectorAll('path[data-route]').length];",
                vec![],
            )
            .await
            .unwrap();
        if seen[1] == "live" {
            break (seen[0].clone(), seen[2].as_u64().unwrap());
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no routes on the map: {seen}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(
        status,
        json!("running"),
        "the routes came while the job ran"
    );
    assert!(routes > 0);
    browser
        .wait()
        .at_most(Duration::from_secs(60))
        .for_element(Locator::Css("#map[data-state='solved']"))
        .await
        .expect("then the solution");

    // A long job (big enough that it cannot stall before the click), cancelled from the page:
    // its best-so-far is drawn.
    submit_generated(&browser, "100", "5000", "60").await;
    browser
        .wait()
        .at_most(Duration::from_secs(30))
        .for_element(Locator::Css("#status[data-state='running']"))
        .await
        .expect("the job runs");
    click(&browser, "cancel").await;
    browser
        .wait()
        .at_most(Duration::from_secs(30))
        .for_element(Locator::Css("#status[data-state='cancelled']"))
        .await
        .expect("the job is cancelled");
    assert_eq!(
        browser
            .find(Locator::Id("map"))
            .await
            .unwrap()
            .attr("data-state")
            .await
            .unwrap()
            .as_deref(),
        Some("solved"),
        "the best-so-far is drawn"
    );

    assert_eq!(
        severe_log(&driver, &browser).await,
        Vec::<String>::new(),
        "no errors so far (nor an icon's 404)"
    );

    // An invalid problem (a coordinate that is not a number, which the map must not draw as
    // NaN): the problem JSON's title and the field at fault, and nothing left of the last job.
    type_into(
        &browser,
        "#problem",
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, "y"]}]}"#,
    )
    .await;
    click(&browser, "submit").await;
    let field = browser
        .wait()
        .at_most(Duration::from_secs(10))
        .for_element(Locator::Css("#error li[data-pointer^='/tasks/0/location']"))
        .await
        .expect("the offending field is shown");
    assert!(field.text().await.unwrap().contains("/tasks/0/location"));
    let left: Value = browser
        .execute(
            "return [document.getElementById('progress').textContent,
                     document.getElementById('map-caption').textContent,
                     [...document.querySelectorAll('.links a')].filter((a) => !a.hidden).length,
                     document.getElementById('map').getAttribute('viewBox')];",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(left[0], "", "the last job's progress line is gone");
    assert!(
        left[1]
            .as_str()
            .unwrap()
            .starts_with("Depots are triangles"),
        "the last job's caption is gone: {left}"
    );
    assert_eq!(left[2], 0, "the last job's links are gone");
    assert!(
        !left[3].as_str().unwrap().contains("NaN"),
        "viewBox {}",
        left[3]
    );
    let errors = severe_log(&driver, &browser).await;
    assert!(
        errors
            .iter()
            .all(|e| e.contains("/v1/jobs") && e.contains("422")),
        "only the refusal is an error: {errors:?}"
    );
    let title = browser.find(Locator::Css("#error .title")).await.unwrap();
    assert!(title.text().await.unwrap().contains("Unprocessable Entity"));
    let errors: Value = browser
        .execute(
            "return document.getElementById('status').dataset.state",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(errors, json!("error"));
    browser.close().await.unwrap();
}

/// With API keys: the page's call without a key shows the 401; with the key typed in, every
/// call carries it (submit, the event stream, the solution, a picture link); the key outlives
/// a reload of the tab (session storage).
#[tokio::test]
async fn the_page_works_with_an_api_key() {
    let Some(program) = chromedriver() else {
        return;
    };
    let _one = ONE_BROWSER.lock().await;
    let app = spawn_with(|c| c.api_keys = Some(crate::keys::keys())).await;
    let driver = Driver::start(&program);
    let browser = driver.browser().await;
    browser.goto(&app.url("/")).await.unwrap();

    submit_generated(&browser, "3", "30", "0.5").await;
    let title = browser
        .wait()
        .at_most(Duration::from_secs(10))
        .for_element(Locator::Css("#error .title"))
        .await
        .expect("the refusal is shown");
    assert!(title.text().await.unwrap().contains("Unauthorized (401)"));
    let focused: Value = browser
        .execute("return document.activeElement.id;", vec![])
        .await
        .unwrap();
    assert_eq!(
        focused,
        json!("api-key"),
        "the key field is where to go next"
    );
    assert_eq!(app.stored_jobs().await, 0);

    type_into(&browser, "#api-key", crate::keys::KEY).await;
    browser.refresh().await.unwrap();
    let kept: Value = browser
        .execute(
            "return [document.getElementById('api-key').value,
                     sessionStorage.getItem('mtsp-api-key')];",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(kept, json!([crate::keys::KEY, crate::keys::KEY]));

    submit_generated(&browser, "3", "30", "0.5").await;
    browser
        .wait()
        .at_most(Duration::from_secs(60))
        .for_element(Locator::Css("#map[data-state='solved']"))
        .await
        .expect("the map shows the solution, fetched with the key");
    let seen: Value = browser
        .execute(
            "return [document.getElementById('status').dataset.state,
                     document.getElementById('error').hidden,
                     document.querySelectorAll('#chart circle[data-point]').length];",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(seen[0], "succeeded", "{seen}");
    assert_eq!(seen[1], true, "no error: {seen}");
    assert!(
        seen[2].as_u64().unwrap() > 0,
        "the stream's reports: {seen}"
    );
    assert_eq!(app.stored_jobs().await, 1);

    // A picture link cannot send the header: the page fetches it and opens what came back.
    click(&browser, "link-svg").await;
    let started = Instant::now();
    while browser.windows().await.unwrap().len() < 2 {
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "the picture never opened"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let errors = severe_log(&driver, &browser).await;
    assert!(
        errors
            .iter()
            .all(|e| e.contains("/v1/jobs") && e.contains("401")),
        "only the keyless call failed: {errors:?}"
    );
    browser.close().await.unwrap();
}

/// The map's fleet marks, read in one script: each route line's agent, points and whether it
/// closes; the centres of the start squares and end diamonds; the hollow (left out) tasks; every
/// task circle's centre; the caption and whether the fleet legend shows.
const FLEET_MARKS: &str = "
    const map = document.getElementById('map');
    const centre = (e) => { const b = e.getBBox(); return [b.x + b.width / 2, b.y + b.height / 2]; };
    const points = (d) => d.replace(/[MZ]/g, '').split('L').map((q) => q.split(',').map(Number));
    return {
      routes: [...map.querySelectorAll('path[data-route]')].map((p) => ({
        agent: p.dataset.agent, points: points(p.getAttribute('d')),
        closed: p.getAttribute('d').endsWith('Z')})),
      starts: [...map.querySelectorAll('rect[data-start]')].map((e) => [e.dataset.start, centre(e)]),
      ends: [...map.querySelectorAll('path[data-end]')].map((e) => [e.dataset.end, centre(e)]),
      hollow: [...map.querySelectorAll('circle[data-unassigned]')].map((c) => [c.dataset.task, c.getAttribute('fill')]),
      circles: Object.fromEntries([...map.querySelectorAll('circle[data-task]')].map((c) =>
        [c.dataset.task, [+c.getAttribute('cx'), +c.getAttribute('cy')]])),
      caption: document.getElementById('map-caption').textContent,
      legend: !(document.getElementById('map-legend') || {hidden: true}).hidden,
    };";

/// Two screen points within the rounding of the map's attributes (one decimal).
fn near(p: &Value, q: &Value) -> bool {
    let (p, q) = (p.as_array().unwrap(), q.as_array().unwrap());
    (0..2).all(|i| (p[i].as_f64().unwrap() - q[i].as_f64().unwrap()).abs() < 0.25)
}

/// A fleet problem on the page: agent `a` runs from its own start to its own end, `b`'s route is
/// open and stops at its last task, `c` is an ordinary closed route; the tasks the plan leaves
/// out (the gripper task no agent can do, and those beyond the agents' `max_tasks`) are hollow,
/// and the caption counts them. Then a problem without fleet fields shows none of it.
#[tokio::test]
async fn the_page_shows_a_fleets_starts_ends_open_routes_and_left_out_tasks() {
    let Some(program) = chromedriver() else {
        return;
    };
    let _one = ONE_BROWSER.lock().await;
    let app = spawn_app().await;
    let driver = Driver::start(&program);
    let browser = driver.browser().await;
    browser.goto(&app.url("/")).await.unwrap();

    let problem = json!({
        "agents": [
            {"id": "a", "depot": [0, 0], "start": [0, 50], "end": [50, 0], "max_tasks": 2},
            {"id": "b", "depot": [100, 0], "end": "open", "max_tasks": 2},
            {"id": "c", "depot": [100, 100], "max_tasks": 1}],
        "tasks": [
            {"id": "t0", "location": [10, 40]}, {"id": "t1", "location": [40, 10]},
            {"id": "t2", "location": [90, 20]}, {"id": "t3", "location": [80, 40]},
            {"id": "t4", "location": [90, 90]}, {"id": "t5", "location": [60, 60]},
            {"id": "grip", "location": [50, 50], "skills": ["gripper"]}],
        "options": {"unassigned": "allow", "time_limit_s": 0.5}});
    type_into(&browser, "#problem", &problem.to_string()).await;
    click(&browser, "submit").await;
    browser
        .wait()
        .at_most(Duration::from_secs(60))
        .for_element(Locator::Css("#map[data-state='solved']"))
        .await
        .expect("the map shows the solution");
    let href = browser
        .find(Locator::Id("download-json"))
        .await
        .unwrap()
        .attr("href")
        .await
        .unwrap()
        .expect("a download link");
    let id = href
        .trim_start_matches("/v1/jobs/")
        .trim_end_matches("/solution")
        .to_string();
    let solution = app.solution(&id).await;
    let seen = browser.execute(FLEET_MARKS, vec![]).await.unwrap();

    // Starts and ends: only agent a's are away from its depot.
    let starts = seen["starts"].as_array().unwrap();
    let ends = seen["ends"].as_array().unwrap();
    assert_eq!(starts.len(), 1, "{seen}");
    assert_eq!(ends.len(), 1, "{seen}");
    assert_eq!((&starts[0][0], &ends[0][0]), (&json!("a"), &json!("a")));
    assert!(
        !near(&starts[0][1], &ends[0][1]),
        "start and end are apart: {seen}"
    );

    // One line per agent that travels: every busy one, and a even when idle.
    let routes = seen["routes"].as_array().unwrap();
    let mut drawn: Vec<String> = routes
        .iter()
        .map(|r| r["agent"].as_str().unwrap().to_string())
        .collect();
    let mut travel: Vec<String> = solution
        .routes
        .iter()
        .filter(|r| !r.tasks.is_empty() || r.agent == "a")
        .map(|r| r.agent.to_string())
        .collect();
    drawn.sort_unstable();
    travel.sort_unstable();
    assert_eq!(drawn, travel, "{seen}");
    let line = |agent: &str| routes.iter().find(|r| r["agent"] == agent).unwrap();
    let a = line("a");
    let pts = a["points"].as_array().unwrap();
    assert_eq!(a["closed"], false, "a does not return to its depot: {a}");
    assert!(near(&pts[0], &starts[0][1]), "a leaves from its start: {a}");
    assert!(
        near(pts.last().unwrap(), &ends[0][1]),
        "a stops at its end: {a}"
    );
    let b_route = solution.routes.iter().find(|r| r.agent == "b").unwrap();
    let last = b_route
        .tasks
        .last()
        .expect("b serves tasks (room is short)");
    let b = line("b");
    assert_eq!(b["closed"], false, "b's route is open: {b}");
    assert!(
        near(
            b["points"].as_array().unwrap().last().unwrap(),
            &seen["circles"][last.to_string()]
        ),
        "b stops at its last task {last}: {seen}"
    );
    if solution
        .routes
        .iter()
        .any(|r| r.agent == "c" && !r.tasks.is_empty())
    {
        assert_eq!(
            line("c")["closed"],
            true,
            "c goes back to its depot: {seen}"
        );
    }

    // The left-out tasks: hollow, counted in the caption, the gripper task among them.
    let unassigned = solution
        .unassigned
        .as_ref()
        .expect("a fleet solution lists them");
    let mut expected: Vec<String> = unassigned.iter().map(|u| u.task.to_string()).collect();
    let hollow = seen["hollow"].as_array().unwrap();
    let mut shown: Vec<String> = hollow
        .iter()
        .map(|h| h[0].as_str().unwrap().to_string())
        .collect();
    expected.sort_unstable();
    shown.sort_unstable();
    assert_eq!(shown, expected, "{seen}");
    assert!(shown.contains(&"grip".to_string()), "{seen}");
    assert!(
        hollow.iter().all(|h| h[1] == "none"),
        "hollow markers: {seen}"
    );
    assert_eq!(seen["circles"].as_object().unwrap().len(), 7);
    let caption = seen["caption"].as_str().unwrap();
    assert!(
        caption.contains(&format!("unassigned {}", unassigned.len())),
        "the caption counts them: {caption}"
    );
    assert_eq!(seen["legend"], true, "{seen}");
    let png = browser.screenshot().await.unwrap();
    let artifacts = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap()
        .join("artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    std::fs::write(artifacts.join("page-fleet.png"), png).unwrap();

    // Without fleet fields: closed routes, no starts, ends, hollow tasks, count or legend.
    submit_generated(&browser, "3", "20", "0.3").await;
    browser
        .wait()
        .at_most(Duration::from_secs(60))
        .for_element(Locator::Css("#map[data-state='solved']"))
        .await
        .expect("the plain problem's solution");
    let seen = browser.execute(FLEET_MARKS, vec![]).await.unwrap();
    assert_eq!(seen["starts"], json!([]), "{seen}");
    assert_eq!(seen["ends"], json!([]), "{seen}");
    assert_eq!(seen["hollow"], json!([]), "{seen}");
    let routes = seen["routes"].as_array().unwrap();
    assert!(
        !routes.is_empty() && routes.iter().all(|r| r["closed"] == true),
        "{seen}"
    );
    assert!(
        !seen["caption"].as_str().unwrap().contains("unassigned"),
        "{seen}"
    );
    assert_eq!(seen["legend"], false, "{seen}");

    assert_eq!(
        severe_log(&driver, &browser).await,
        Vec::<String>::new(),
        "no errors"
    );
    browser.close().await.unwrap();
}
