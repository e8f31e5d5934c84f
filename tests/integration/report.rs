//! `flexbeam report` and `run --report`/`--plot`: the page opened in a real headless browser
//! (Chromium, which `.ci/run` installs when missing), `shape.csv` read back, and the size of
//! the page for the shipped scenarios.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn flexbeam(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexbeam")).args(args).output().expect("flexbeam runs")
}

fn shipped(name: &str) -> String {
    PathBuf::from(crate::common::REPO).join("scenarios").join(name).to_string_lossy().into_owned()
}

/// The browser: `FLEXBEAM_BROWSER`, else the first of chromium, chromium-browser, google-chrome
/// on the PATH. Missing, the test fails and says how to get one.
fn browser() -> PathBuf {
    if let Some(b) = std::env::var_os("FLEXBEAM_BROWSER") {
        return PathBuf::from(b);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            if dir.join(name).is_file() {
                return dir.join(name);
            }
        }
    }
    panic!(
        "the report test needs Chromium: `apt-get install chromium` (as .ci/run does), or set FLEXBEAM_BROWSER to \
        a Chromium-based browser"
    );
}

/// Headless Chromium on `page` with `args` after the flags a closed, sandboxless machine needs,
/// letting the page's timers run for `virtual_ms` of virtual time.
fn headless(page: &Path, profile: &Path, virtual_ms: u32, args: &[&str]) -> Output {
    let url = format!("file://{}", page.display());
    Command::new(browser())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
        ])
        .args(["--disable-component-update", "--disable-sync", "--enable-logging=stderr", "--v=0"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--virtual-time-budget={virtual_ms}"))
        .args(args)
        .arg(url)
        .output()
        .expect("the browser starts")
}

/// The value of attribute `name` on the element with `id` in serialised HTML.
fn attribute(dom: &str, id: &str, name: &str) -> Option<String> {
    let at = dom.find(&format!("id=\"{id}\""))?;
    let start = dom[..at].rfind('<')?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!("{name}=\"");
    let from = tag.find(&key)? + key.len();
    Some(tag[from..from + tag[from..].find('"')?].to_owned())
}

/// The text of the element with `id` (up to its first tag) in serialised HTML.
fn text_of(dom: &str, id: &str) -> String {
    let at = dom.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no #{id} in the page"));
    let open = at + dom[at..].find('>').unwrap() + 1;
    dom[open..open + dom[open..].find('<').unwrap()].to_owned()
}

/// The report of the shipped three-armed tree (trimmed to 4 s) opened in a real browser: it
/// renders a page of the window's size that is not blank, its script runs without errors, and
/// the animation advances between two virtual times.
#[test]
fn the_report_renders_and_animates_in_a_browser() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("tree_T.toml")).unwrap().replace("t_end = 30.0", "t_end = 4.0");
    let file = dir.path().join("tree.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let o = flexbeam(&["report", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let page = out.join("tree_T/report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    for needle in [
        "<canvas id=\"anim\"",
        "id=\"play\"",
        "id=\"slider\"",
        "id=\"scale\"",
        "inertial frame",
        "hub frame",
        "Models run",
        "arm",
        "left",
        "right",
    ] {
        assert!(html.contains(needle), "the page has {needle}");
    }
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"), "nothing is fetched from the network");

    // A screenshot of the window's size that is not blank.
    let shot = dir.path().join("shot.png");
    let o = headless(
        &page,
        &dir.path().join("profile1"),
        1500,
        &["--window-size=1200,1600", &format!("--screenshot={}", shot.display())],
    );
    assert!(shot.is_file(), "a screenshot was written: {}", String::from_utf8_lossy(&o.stderr));
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height), (1200, 1600));
    let channels = info.line_size / info.width as usize;
    let inked = pixels.chunks(channels).filter(|p| p[..3].iter().any(|c| *c < 200)).count();
    let share = inked as f64 / (info.width * info.height) as f64;
    assert!(share > 0.02, "the page is not blank: {:.1} % of its pixels are drawn", 100.0 * share);

    // The script runs: no error on the console or in the page, and the frame advances with time.
    let early = headless(&page, &dir.path().join("profile2"), 300, &["--dump-dom"]);
    let late = headless(&page, &dir.path().join("profile3"), 3000, &["--dump-dom"]);
    for o in [&early, &late] {
        let console = String::from_utf8_lossy(&o.stderr);
        assert!(!console.contains("Uncaught") && !console.contains("CONSOLE"), "console: {console}");
        let dom = String::from_utf8_lossy(&o.stdout);
        assert_eq!(text_of(&dom, "errors"), "", "errors shown in the page");
    }
    let frame = |o: &Output| -> usize {
        let dom = String::from_utf8_lossy(&o.stdout);
        attribute(&dom, "anim", "data-frame")
            .unwrap_or_else(|| panic!("the script drew a frame: {dom}"))
            .parse()
            .unwrap()
    };
    let (a, b) = (frame(&early), frame(&late));
    assert!(b > a, "the animation advances: frame {a} at 0.3 s, {b} at 3 s");
    let counter = text_of(&String::from_utf8_lossy(&late.stdout), "counter");
    assert!(counter == format!("frame {} of 201", b + 1), "{counter}");
}

/// `output.shape = true` writes `shape.csv`: every node of every beam at every sample, whose
/// beam ends are the CSV's end columns (in the beam's axes); `run --plot` draws `shape.*`.
#[test]
fn shape_csv_holds_every_node_and_agrees_with_the_ends() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("right_angle.toml"))
        .unwrap()
        .replace("t_end = 30.0", "t_end = 2.0")
        .replace("[output]", "[output]\nshape = true");
    let file = dir.path().join("ra.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let o = flexbeam(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--plot"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let folder = out.join("right_angle");
    for f in ["shape.csv", "shape.png", "shape.svg", "response.png"] {
        assert!(folder.join(f).is_file(), "{f}");
    }
    let (header, rows) = flexbeam::output::read_csv(&folder.join("shape.csv")).unwrap();
    assert_eq!(header, ["model", "t", "beam", "s", "x0", "y0", "dx", "dy"]);
    // 201 samples, 21 + 3 nodes (the joint once per beam), two models.
    assert_eq!(rows.len(), 201 * 24 * 2);
    let (_, full) = flexbeam::output::read_csv(&folder.join("full.csv")).unwrap();
    let number = |s: &str| s.parse::<f64>().unwrap();
    for (i, sample) in full.iter().enumerate() {
        let at = |beam: &str, s: f64| {
            rows.iter()
                .find(|r| {
                    r[0] == "full"
                        && number(&r[1]) == number(&sample[0])
                        && r[2] == beam
                        && (number(&r[3]) - s).abs() < 1e-9
                })
                .unwrap_or_else(|| panic!("{beam} at {s} m, sample {i}"))
        };
        // beam1 along a1: v = dy, u = dx; beam2 at -90 deg: v = dx, u = -dy.
        let (e1, e2) = (at("beam1", 10.0), at("beam2", 1.0));
        for (got, want) in [
            (number(&e1[7]), number(&sample[1])),
            (number(&e1[6]), number(&sample[2])),
            (number(&e2[6]), number(&sample[3])),
            (-number(&e2[7]), number(&sample[4])),
        ] {
            assert!((got - want).abs() <= 1e-9 * want.abs().max(1e-6), "sample {i}: {got} vs {want}");
        }
        let root = at("beam1", 0.0);
        assert_eq!((number(&root[6]), number(&root[7])), (0.0, 0.0), "the clamped root does not move");
    }
    // Without the key no shape.csv, and a run that does not ask for it removes an earlier one.
    let o = flexbeam(&["run", &shipped("right_angle.toml"), "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(!folder.join("shape.csv").exists() && !folder.join("shape.png").exists());
}

/// The report of a 30 s run with 3001 samples stays small: every shipped scenario's page is
/// under 2 MB (the animation is thinned to at most 300 frames).
#[test]
fn reports_of_the_shipped_scenarios_stay_under_two_megabytes() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["right_angle.toml", "tree_T.toml", "robot_arm_slew.toml"] {
        let o = flexbeam(&["report", &shipped(name), "--out", dir.path().to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let stem = name.trim_end_matches(".toml");
        let bytes = std::fs::metadata(dir.path().join(stem).join("report.html")).unwrap().len();
        assert!(bytes < 2_000_000, "{name}: report.html is {bytes} bytes");
        let html = std::fs::read_to_string(dir.path().join(stem).join("report.html")).unwrap();
        let frames = html.matches("frame 1 of ").count();
        assert_eq!(frames, 1, "{name}: one frame counter");
    }
}

/// The report shows only studies of the scenario it reports: a study of the file records the
/// fingerprint of its text (`stiffening.source.json`), and after the file changes (a 2.0 kg tip
/// mass made 2.02 kg) the page leaves the old study out, saying why, until it is run again.
#[test]
fn the_report_leaves_out_studies_of_another_version_of_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_string_lossy().into_owned();
    let file = dir.path().join("payload.toml");
    let text = |mass: &str| {
        format!(
            "[[beam]]\nlength = 5.0\nangle_deg = 0.0\nelements = 4\n[[mass]]\nat = \"beam1\"\nmass = {mass}\n\
             [motion]\nprofile = \"spin-up\"\nomega_s = 2.0\nt_s = 1.0\n[simulation]\nt_end = 0.2\nmodels = \
                 [\"full\"]\n"
        )
    };
    let f = file.to_string_lossy().into_owned();
    let page = || std::fs::read_to_string(dir.path().join("payload/report.html")).unwrap();
    std::fs::write(&file, text("2.0")).unwrap();
    assert_eq!(flexbeam(&["compare", "stiffening", &f, "--out", &out, "-q"]).status.code(), Some(0));
    assert!(dir.path().join("payload/stiffening.source.json").is_file());
    assert_eq!(flexbeam(&["report", &f, "--out", &out, "-q"]).status.code(), Some(0));
    let study = std::fs::read_to_string(dir.path().join("payload/stiffening.md")).unwrap();
    let first_row = study.lines().find(|l| l.starts_with("| stiffened")).expect("a stiffened row").to_owned();
    assert!(
        page().contains(&first_row.split(" | ").nth(2).unwrap().to_owned()) && !page().contains("Left out"),
        "the study of this file is shown"
    );
    std::fs::write(&file, text("2.02")).unwrap();
    assert_eq!(flexbeam(&["report", &f, "--out", &out, "-q"]).status.code(), Some(0));
    assert!(page().contains("Left out: <code>stiffening.md</code>"), "the study of the 2.0 kg file is marked");
    assert!(!page().contains("<table><tr><th>variant"), "and its table left out");
    assert_eq!(flexbeam(&["compare", "stiffening", &f, "--out", &out, "-q"]).status.code(), Some(0));
    assert_eq!(flexbeam(&["report", &f, "--out", &out, "-q"]).status.code(), Some(0));
    assert!(!page().contains("Left out"), "run again, the study is shown");
}
