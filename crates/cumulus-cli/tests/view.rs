//! `cumulus view` end to end: the viewer opens a window on a virtual X server (Xvfb) with the
//! software GPU, renders, takes screenshots through its own code paths and exits on request; a
//! scene it saves renders to the same image with `cumulus render`.
//!
//! Needs `Xvfb` on PATH when `DISPLAY` is unset (Debian/Ubuntu: `apt-get install xvfb`);
//! `CUMULUS_SKIP_GPU_TESTS=1` skips these tests instead.

mod common;

use common::{gpu_tests_skipped, scratch, stderr};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The particle LUTs shared by these tests, so they are computed once.
fn lut_cache() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-lut-cache")
}

/// The X display the viewer runs on: `DISPLAY` if set, else a private Xvfb (killed on drop).
struct Display {
    name: String,
    server: Option<Child>,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(server) = &mut self.server {
            let _ = server.kill();
            let _ = server.wait();
        }
    }
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
}

/// A display for one test (`slot` keeps parallel tests on different display numbers), or
/// `None` when GPU tests are skipped.
fn display(slot: u32) -> Option<Display> {
    if gpu_tests_skipped() {
        return None;
    }
    if let Ok(name) = std::env::var("DISPLAY")
        && !name.is_empty()
    {
        return Some(Display { name, server: None });
    }
    assert!(
        on_path("Xvfb"),
        "the viewer tests need an X display: DISPLAY is unset and Xvfb is not on PATH; install it (Debian/Ubuntu: `apt-get install xvfb`) or set CUMULUS_SKIP_GPU_TESTS=1"
    );
    // Xvfb makes its socket folder if it is missing, but several starting at once race for it
    // and the losers exit: make it first, world-writable and sticky as X expects.
    let sockets = Path::new("/tmp/.X11-unix");
    if !sockets.exists() {
        let _ = std::fs::create_dir_all(sockets);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(sockets, std::fs::Permissions::from_mode(0o1777));
        }
    }
    // A display number unlikely to be taken: from the process id, past the usual ones. A server
    // that exits before its socket appears (the number was taken after all) is retried on the
    // next free one. Every number a slot tries is its slot modulo 4, so two tests of this
    // process never race for one number (the loser would find the winner's socket and use its
    // server, whose end breaks the loser's connection).
    let base = 100 + (std::process::id() % 500) * 4 + slot;
    let free = |n: &u32| {
        !Path::new(&format!("/tmp/.X{n}-lock")).exists() && !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
    };
    let mut next = base;
    for _ in 0..5 {
        let number = (next..base + 400).step_by(4).find(free).expect("a free X display number");
        next = number + 4;
        let server = Command::new("Xvfb")
            .args([format!(":{number}").as_str(), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut display = Display { name: format!(":{number}"), server: Some(server) };
        let socket = PathBuf::from(format!("/tmp/.X11-unix/X{number}"));
        let start = Instant::now();
        loop {
            if socket.exists() {
                return Some(display);
            }
            let exited = display.server.as_mut().is_some_and(|s| matches!(s.try_wait(), Ok(Some(_))));
            if exited || start.elapsed() > Duration::from_secs(60) {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    panic!("Xvfb did not open a display (five tries from :{base})");
}

/// Runs `cumulus` with `args` on `display`, with the shared LUT cache.
fn cumulus(display: Option<&Display>, args: &[&str]) -> Output {
    cumulus_with(display, args, &[])
}

/// [`cumulus`] with more environment variables for the child.
fn cumulus_with(display: Option<&Display>, args: &[&str], envs: &[(&str, &str)]) -> Output {
    let runtime = Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-runtime");
    std::fs::create_dir_all(&runtime).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&runtime, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    let mut command = Command::new(env!("CARGO_BIN_EXE_cumulus"));
    command
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("CUMULUS_CACHE_DIR", lut_cache())
        .env("XDG_RUNTIME_DIR", runtime)
        .env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => command.env("DISPLAY", &d.name),
        None => command.env_remove("DISPLAY"),
    };
    command.envs(envs.iter().copied());
    command.output().expect("cumulus runs")
}

fn rgba(path: &Path) -> image::RgbaImage {
    image::open(path).unwrap_or_else(|e| panic!("{} decodes: {e}", path.display())).to_rgba8()
}

/// Mean absolute difference per channel over a rectangle of two images.
fn mean_diff(a: &image::RgbaImage, b: &image::RgbaImage, x0: u32, y0: u32, w: u32, h: u32) -> f64 {
    let mut sum = 0u64;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            sum += (0..3).map(|c| u64::from(p[c].abs_diff(q[c]))).sum::<u64>();
        }
    }
    sum as f64 / f64::from(3 * w * h)
}

/// Standard deviation of the luminance-ish mean of RGB over the image.
fn spread(img: &image::RgbaImage) -> f64 {
    let values: Vec<f64> = img.pixels().map(|p| (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0).collect();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

#[test]
fn view_renders_clouds_and_panel_takes_screenshots_and_exits() {
    let Some(display) = display(0) else { return };
    let dir = scratch("view_screenshots");
    let (scene, window, exr, frames) =
        (dir.join("scene.png"), dir.join("window.png"), dir.join("scene.exr"), dir.join("frames"));
    let o = cumulus(
        Some(&display),
        &[
            "view",
            "--size",
            "480x270",
            "--set",
            "clouds.lut_quality=low",
            "--frames",
            "3",
            "--screenshot",
            scene.to_str().unwrap(),
            "--screenshot-window",
            window.to_str().unwrap(),
            "--exr",
            exr.to_str().unwrap(),
            "--record",
            frames.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("mean scene frame"), "{}", stderr(&o));
    let (scene_img, window_img) = (rgba(&scene), rgba(&window));
    assert_eq!(scene_img.dimensions(), (480, 270));
    assert_eq!(window_img.dimensions(), (480, 270));
    // Clouds: the sky is far from uniform.
    assert!(spread(&scene_img) > 10.0, "scene spread {}", spread(&scene_img));
    // The panel covers the left of the window: there it is not the scene.
    let panel = mean_diff(&scene_img, &window_img, 10, 60, 100, 150);
    assert!(panel > 20.0, "panel area differs from the scene by only {panel}");
    // Bottom right, clear of the panel and the timings: the scene as rendered.
    let clear = mean_diff(&scene_img, &window_img, 440, 230, 40, 40);
    assert!(clear < 2.0, "the window's scene area differs from the scene screenshot by {clear}");
    let hdr = exr::prelude::read_first_rgba_layer_from_file(
        &exr,
        |res, _| vec![[0f32; 3]; res.width() * res.height()],
        |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * 480 + pos.x()] = [r, g, b],
    )
    .expect("EXR decodes");
    let radiance = &hdr.layer_data.channel_data.pixels;
    assert_eq!(radiance.len(), 480 * 270);
    // Linear radiance, not display values: the sky is thousands of cd/m^2.
    assert!(
        radiance.iter().flatten().all(|v| v.is_finite() && *v >= 0.0) && radiance[0][2] > 100.0,
        "EXR top-left {:?}",
        radiance[0]
    );
    let recorded = std::fs::read_dir(&frames).unwrap().count();
    assert!(recorded >= 3, "{recorded} recorded frames");
    // Atomic writes: no temporary files left beside the outputs.
    let names: Vec<_> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn saved_scene_renders_the_same_image_with_cumulus_render() {
    let Some(display) = display(1) else { return };
    let dir = scratch("view_round_trip");
    let (shot, saved, rendered) = (dir.join("view.png"), dir.join("saved.toml"), dir.join("render.png"));
    let o = cumulus(
        Some(&display),
        &[
            "view",
            "--size",
            "320x180",
            "--set",
            "clouds.lut_quality=low",
            "--set",
            "sun.elevation_deg=20",
            "--set",
            "render.tonemapper=aces",
            "--set",
            "clouds.coverage=0.6",
            "--frames",
            "2",
            "--screenshot",
            shot.to_str().unwrap(),
            "--save-scene",
            saved.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.contains("tonemapper = \"aces\"") && text.contains("size = [320, 180]"), "{text}");
    let o = cumulus(None, &["render", saved.to_str().unwrap(), "-o", rendered.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (rgba(&shot), rgba(&rendered));
    assert_eq!(a.dimensions(), b.dimensions());
    let worst = a.pixels().zip(b.pixels()).flat_map(|(p, q)| (0..4).map(move |c| p[c].abs_diff(q[c]))).max().unwrap();
    assert!(worst <= 1, "viewer and `cumulus render` differ by up to {worst} levels");
}

#[test]
fn view_without_a_display_is_a_clear_error() {
    let o = cumulus(None, &["view", "--frames", "1"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("cannot open a window"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn view_outputs_need_frames() {
    let o = cumulus(None, &["view", "--screenshot", "x.png"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--frames"), "{}", stderr(&o));
}

/// Outputs are checked before a window opens (no display is needed to see the refusal).
#[test]
fn view_outputs_are_checked_before_the_window_opens() {
    let dir = scratch("view_output_checks");
    let jpg = dir.join("x.jpg");
    let o = cumulus(None, &["view", "--frames", "1", "--screenshot", jpg.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--screenshot") && stderr(&o).contains(".jpg"), "{}", stderr(&o));
    let same = dir.join("same.png");
    let same = same.to_str().unwrap();
    let o = cumulus(None, &["view", "--frames", "1", "--screenshot", same, "--screenshot-window", same]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("are the same file"), "{}", stderr(&o));
    let missing = dir.join("no/such/folder/x.exr");
    let o = cumulus(None, &["view", "--frames", "1", "--exr", missing.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(!stderr(&o).contains("cannot open a window"), "{}", stderr(&o));
}

#[test]
fn view_recovers_from_a_lost_device() {
    let Some(display) = display(2) else { return };
    let dir = scratch("view_device_loss");
    let shot = dir.join("after.png");
    // The viewer's test hook destroys its device after the first frame.
    let o = cumulus_with(
        Some(&display),
        &[
            "view",
            "--size",
            "160x90",
            "--set",
            "clouds.lut_quality=low",
            "--frames",
            "3",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
        &[("CUMULUS_VIEWER_TEST_DEVICE_LOSS", "1")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("recreating the GPU device"), "{}", stderr(&o));
    assert_eq!(rgba(&shot).dimensions(), (160, 90));
}

#[test]
fn every_debug_view_renders() {
    let Some(display) = display(3) else { return };
    let dir = scratch("view_debug");
    for view in ["lut-slices", "particle-bounds", "light-map", "tile-heat-map", "segment-count"] {
        let shot = dir.join(format!("{view}.png"));
        let o = cumulus(
            Some(&display),
            &[
                "view",
                "--size",
                "320x180",
                "--set",
                "clouds.lut_quality=low",
                "--frames",
                "2",
                "--debug",
                view,
                "--screenshot-window",
                shot.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{view}: {}", stderr(&o));
        assert!(!stderr(&o).contains("debug view"), "{view}: {}", stderr(&o));
        assert_eq!(rgba(&shot).dimensions(), (320, 180), "{view}");
    }
}
