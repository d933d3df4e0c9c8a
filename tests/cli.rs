//! Tests that drive the `particula` binary: valid and broken scene files,
//! run with JSON, save and resume bit for bit, pictures with content,
//! helpful errors for what a backend or this build does not support.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Whether the program under test has backend `name`: the facade the
/// binary links decides (under `cargo test --workspace` Cargo unifies the
/// facade's features across the workspace, so this package's own feature
/// flags do not say what the binary was built with).
fn compiled(name: &str) -> bool {
    particula::compiled_backends().contains(&name)
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_particula"))
}

/// A fresh folder for one test's files.
fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs a command that must fail and returns its standard error.
fn refused(args: &[&str]) -> String {
    let o = run(args);
    let (_, err) = text(&o);
    assert!(!o.status.success(), "{args:?} succeeded: {err}");
    err
}

/// Runs and parses the one JSON object of `--json`.
fn json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{args:?}: {err}");
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

#[test]
fn scenes_lists_and_writes_every_builtin_and_each_file_validates() {
    let o = run(&["scenes"]);
    let (out, _) = text(&o);
    assert!(o.status.success());
    let names = [
        "demo",
        "cloth_sphere",
        "rope_bridge",
        "hourglass",
        "bead_wire",
        "pendulum_chain",
        "granular_box",
    ];
    for n in names {
        assert!(out.lines().any(|l| l.starts_with(n)), "{n} missing:\n{out}");
    }
    let d = dir("scenes");
    assert!(run(&["scenes", "--write", d.to_str().unwrap()])
        .status
        .success());
    for n in names {
        let f = d.join(format!("{n}.json"));
        let o = run(&["validate", f.to_str().unwrap()]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{n}: {err}");
        assert!(out.contains("valid"), "{out}");
    }
}

#[test]
fn validate_reports_parse_errors_with_position_and_text() {
    let d = dir("broken");
    let f = d.join("broken.json");
    // Line 3 has a misspelt field.
    std::fs::write(
        &f,
        "{\n  \"particles\": {\"positions\": [[0, 0, 0]], \"radius\": {\"uniform\": 0.1}, \"inv_mass\": {\"uniform\": 1}},\n  \"collisons\": {}\n}\n",
    )
    .unwrap();
    let err = refused(&["validate", f.to_str().unwrap()]);
    assert!(err.contains(&format!("{}:3:", f.display())), "{err}");
    assert!(
        err.contains("collisons") && err.contains("collisions"),
        "{err}"
    );
    // The offending line is shown.
    assert!(err.contains("\"collisons\": {}"), "{err}");

    // Not JSON at all.
    std::fs::write(&f, "particles = 3\n").unwrap();
    let err = refused(&["validate", f.to_str().unwrap()]);
    assert!(err.contains(":1:1:"), "{err}");
}

#[test]
fn validate_reports_the_item_index_and_field() {
    let d = dir("invalid");
    let f = d.join("negative.json");
    std::fs::write(
        &f,
        r#"{"particles": {"positions": [[0, 0, 0], [1, 0, 0]], "radius": {"per_particle": [0.1, -0.2]}, "inv_mass": {"uniform": 1}}}"#,
    )
    .unwrap();
    let err = refused(&["validate", f.to_str().unwrap()]);
    assert!(
        err.contains("particle 1") && err.contains("radius") && err.contains("-0.2"),
        "{err}"
    );
    // The same file with the radius fixed is valid.
    std::fs::write(
        &f,
        r#"{"particles": {"positions": [[0, 0, 0], [1, 0, 0]], "radius": {"per_particle": [0.1, 0.2]}, "inv_mass": {"uniform": 1}}}"#,
    )
    .unwrap();
    assert!(run(&["validate", f.to_str().unwrap()]).status.success());
    // A missing file or an unknown built-in lists the built-ins.
    let o = run(&["run", "no_such_scene"]);
    let (_, err) = text(&o);
    assert!(!o.status.success() && err.contains("rope_bridge"), "{err}");
}

#[test]
fn run_json_summary_has_the_fields_and_a_state_hash() {
    let v = json(&[
        "run",
        "bead_wire",
        "--steps",
        "30",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_eq!(v["particles"], 8);
    assert_eq!(v["steps"], 30);
    assert_eq!(v["backend"], "cpu");
    assert_eq!(v["order"], "auto");
    assert_eq!(v["order_run"], "gauss-seidel");
    assert!(v["state_hash"].as_str().unwrap().len() == 16);
    let stages: Vec<&str> = v["stages_run"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert!(
        stages.contains(&"guides") && stages.contains(&"contacts"),
        "{stages:?}"
    );
    // The same run twice: the same bits; a different number of steps: not.
    let again = json(&[
        "run",
        "bead_wire",
        "--steps",
        "30",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_eq!(v["state_hash"], again["state_hash"]);
    let other = json(&[
        "run",
        "bead_wire",
        "--steps",
        "31",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_ne!(v["state_hash"], other["state_hash"]);
}

#[test]
fn save_and_resume_is_bit_identical_on_cpu_and_rayon_f32_and_f64() {
    let d = dir("resume");
    let mut backends = vec!["cpu"];
    if compiled("rayon") {
        backends.push("rayon");
    }
    for backend in backends {
        for precision in ["f32", "f64"] {
            // Sorted cells: the strategy that reorders the state.
            let common = [
                "--backend",
                backend,
                "--precision",
                precision,
                "--grid",
                "sorted",
                "--json",
            ];
            let mut straight = vec!["run", "pendulum_chain", "--steps", "200"];
            straight.extend(common);
            let a = json(&straight);
            let f = d.join(format!("{backend}-{precision}.state"));
            let mut first = vec![
                "run",
                "pendulum_chain",
                "--steps",
                "100",
                "--save",
                f.to_str().unwrap(),
            ];
            first.extend(common);
            let half = json(&first);
            assert_ne!(half["state_hash"], a["state_hash"]);
            let b = json(&["resume", f.to_str().unwrap(), "--steps", "100", "--json"]);
            assert_eq!(b["backend"], backend);
            assert_eq!(b["total_steps"], 200);
            assert_eq!(
                a["state_hash"], b["state_hash"],
                "{backend} {precision}: 200 straight vs 100 + resume + 100"
            );
        }
    }
}

#[test]
fn a_damaged_state_file_is_refused() {
    let d = dir("damaged");
    let f = d.join("s.state");
    let o = run(&[
        "run",
        "bead_wire",
        "--steps",
        "5",
        "--backend",
        "cpu",
        "--save",
        f.to_str().unwrap(),
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let mut bytes = std::fs::read(&f).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 1;
    std::fs::write(&f, &bytes).unwrap();
    let err = refused(&["resume", f.to_str().unwrap(), "--steps", "5"]);
    assert!(err.contains("checksum"), "{err}");
}

/// Fraction of pixels that are not the most common colour (the background
/// is a gradient, so it is measured against each row's first pixel).
fn drawn_fraction(png_path: &Path) -> f64 {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let mut drawn = 0;
    for y in 0..h {
        let row = &buf[3 * w * y..3 * w * (y + 1)];
        let bg = &row[0..3];
        drawn += row.chunks_exact(3).filter(|c| *c != bg).count();
    }
    drawn as f64 / (w * h) as f64
}

#[test]
fn frames_and_gif_have_content() {
    let d = dir("frames");
    let frames = d.join("f");
    let gif = d.join("a.gif");
    let o = run(&[
        "run",
        "cloth_sphere",
        "--steps",
        "20",
        "--every",
        "10",
        "--backend",
        "cpu",
        "--size",
        "160x120",
        "--frames",
        frames.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
        "--camera",
        "orthographic",
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    // Frames 0, 10 and 20.
    let mut names: Vec<String> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    );
    for n in &names {
        let f = drawn_fraction(&frames.join(n));
        // A 3.1 m cloth and a 1.2 m ball fill a good part of a view fitted
        // to them; a blank or fully painted frame fails.
        assert!(f > 0.05 && f < 0.95, "{n}: {f}");
    }
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a"));
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts.read_info(std::io::Cursor::new(bytes)).unwrap();
    let mut count = 0;
    while dec.read_next_frame().unwrap().is_some() {
        count += 1;
    }
    assert_eq!(count, 3);
}

#[test]
fn unsupported_options_say_what_is_supported_and_how_to_change_it() {
    // Gauss–Seidel asked for explicitly on rayon.
    if compiled("rayon") {
        let err = refused(&[
            "run",
            "rope_bridge",
            "--backend",
            "rayon",
            "--order",
            "gauss-seidel",
            "--steps",
            "1",
        ]);
        for want in ["gauss-seidel", "jacobi", "coloured", "--order", "cpu"] {
            assert!(err.contains(want), "`{want}` missing: {err}");
        }
        // The default order runs there, and says what it resolved to.
        let v = json(&[
            "run",
            "rope_bridge",
            "--backend",
            "rayon",
            "--steps",
            "2",
            "--json",
        ]);
        assert_eq!(v["order_run"], "coloured");
    }
    // A backend that is not compiled in, and one that does not exist.
    let err = refused(&["run", "bead_wire", "--backend", "quantum", "--steps", "1"]);
    assert!(err.contains("cpu") && err.contains("quantum"), "{err}");
    if !compiled("gpu") {
        let err = refused(&["run", "bead_wire", "--backend", "gpu", "--steps", "1"]);
        assert!(err.contains("--features gpu"), "{err}");
    }
}

#[test]
fn compare_runs_every_compiled_backend_side_by_side() {
    let o = run(&["compare", "bead_wire", "--steps", "20"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.lines().any(|l| l.starts_with("| cpu |")), "{out}");
    if compiled("rayon") {
        assert!(out.lines().any(|l| l.starts_with("| rayon |")), "{out}");
    }
    // One order everywhere (auto becomes coloured for all; or Jacobi): the
    // CPU backends agree bit for bit (docs/MODEL.md §4.2, §4.4), so the state
    // hashes are equal.
    for order in [None, Some("jacobi")] {
        let mut args = vec![
            "compare",
            "rope_bridge",
            "--steps",
            "20",
            "--backend",
            "cpu,rayon",
            "--json",
        ];
        if let Some(o) = order {
            args.extend(["--order", o]);
        }
        let o = run(&args);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let rows = v["backends"].as_array().unwrap();
        assert_eq!(rows[0]["order_run"], order.unwrap_or("coloured"));
        if compiled("rayon") {
            assert_eq!(rows[0]["state_hash"], rows[1]["state_hash"], "{v}");
            assert_eq!(rows[1]["max_position_difference"], 0.0);
        }
    }
}

#[test]
fn scenes_write_does_not_replace_files_without_force() {
    let d = dir("scenes_force");
    let w = d.to_str().unwrap();
    assert!(run(&["scenes", "--write", w]).status.success());
    let demo = d.join("demo.json");
    std::fs::write(&demo, "{\"mine\": true}").unwrap();
    let err = refused(&["scenes", "--write", w]);
    assert!(
        err.contains("demo.json") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&demo).unwrap(), "{\"mine\": true}");
    assert!(run(&["scenes", "--write", w, "--force"]).status.success());
    assert!(std::fs::read_to_string(&demo)
        .unwrap()
        .contains("generators"));
}

#[test]
fn numbers_and_counts_read_as_a_person_writes_them() {
    let d = dir("plurals");
    let f = d.join("one.json");
    std::fs::write(
        &f,
        r#"{"particles": {"positions": [[0, 1, 0]], "radius": 0.1}}"#,
    )
    .unwrap();
    let o = run(&["run", f.to_str().unwrap(), "--steps", "2", "--no-progress"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("— 1 particle\n"), "{out}");
    assert!(
        out.contains("dt 0.01667 s, substeps auto → 1 (base), iterations auto → 8 (base)"),
        "{out}"
    );
    let o = run(&["validate", f.to_str().unwrap()]);
    let (out, _) = text(&o);
    assert!(out.contains("valid — 1 particle;"), "{out}");
    // Contacts are on (the file leaves `collisions` out) but one particle
    // has nothing to touch; the order after `auto` is named.
    assert!(
        out.contains("stages integrate") && out.contains("order auto"),
        "{out}"
    );
}

/// The delays (hundredths of a second) of a GIF's frames.
fn gif_delays(path: &Path) -> Vec<u16> {
    let bytes = std::fs::read(path).unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts.read_info(std::io::Cursor::new(bytes)).unwrap();
    let mut delays = Vec::new();
    while let Some(frame) = dec.read_next_frame().unwrap() {
        delays.push(frame.delay);
    }
    delays
}

#[test]
fn gif_frames_last_the_simulated_time_between_them() {
    let d = dir("gif_delay");
    // dt = 1/60 s: every 6 steps is 0.1 s (10 cs), every 30 is 0.5 s.
    for (every, delay) in [("6", 10), ("30", 50)] {
        let gif = d.join(format!("every{every}.gif"));
        let o = run(&[
            "run",
            "bead_wire",
            "--steps",
            "60",
            "--every",
            every,
            "--backend",
            "cpu",
            "--size",
            "32x32",
            "--no-progress",
            "--gif",
            gif.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
        let delays = gif_delays(&gif);
        assert_eq!(delays.len(), 60 / every.parse::<usize>().unwrap() + 1);
        assert!(
            delays.iter().all(|&x| x == delay),
            "every {every}: {delays:?}"
        );
    }
}

#[test]
fn resume_frames_continue_the_numbering() {
    let d = dir("resume_frames");
    let state = d.join("s.state");
    let (first, second) = (d.join("first"), d.join("second"));
    let o = run(&[
        "run",
        "bead_wire",
        "--steps",
        "20",
        "--every",
        "10",
        "--backend",
        "cpu",
        "--size",
        "32x32",
        "--no-progress",
        "--frames",
        first.to_str().unwrap(),
        "--save",
        state.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let o = run(&[
        "resume",
        state.to_str().unwrap(),
        "--steps",
        "20",
        "--every",
        "10",
        "--size",
        "32x32",
        "--no-progress",
        "--frames",
        second.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let names = |p: &Path| {
        let mut n: Vec<String> = std::fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    assert_eq!(
        names(&first),
        ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    );
    // Steps 30 and 40; step 20 is the first run's last frame, not drawn again.
    assert_eq!(names(&second), ["frame_00003.png", "frame_00004.png"]);
}

/// A column of 3 × 3 grains, `layers` high, resting in a box (radius
/// 5 cm, 0.1 % gaps), as a scene file.
fn column(d: &Path, layers: u32) -> PathBuf {
    use particula::glam::{DVec3, UVec3};
    let mut b = particula::SceneBuilder::new();
    let (r, gap) = (0.05, 0.1001);
    b.block(DVec3::splat(r), UVec3::new(3, layers, 3), gap, r, 1.0);
    b.collider(particula::Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(
            3.0 * gap + 0.001,
            2.0 * layers as f64 * gap,
            3.0 * gap + 0.001,
        ),
        side: particula::Side::Inside,
    });
    b.collisions(particula::GridStrategy::SortedCells);
    let f = d.join(format!("column{layers}.json"));
    std::fs::write(&f, b.build().to_json().unwrap()).unwrap();
    f
}

#[test]
fn a_deep_column_with_one_substep_is_reported_unstable_with_advice_and_strict_fails() {
    let d = dir("column");
    let f = column(&d, 40);
    let f = f.to_str().unwrap();
    // 40 layers, one Jacobi substep of 8 iterations: the corrections do
    // not reach down the stack within a step (docs/MODEL.md §4.6) and the
    // grains sink through each other.
    let few = [
        "run",
        f,
        "--backend",
        "cpu",
        "--order",
        "jacobi",
        "--substeps",
        "1",
        "--iterations",
        "8",
        "--steps",
        "60",
    ];
    let mut strict = few.to_vec();
    strict.push("--strict");
    let err = refused(&strict);
    assert!(
        err.contains("--strict")
            && err.contains("collapse at step")
            && err.contains("--substeps 4"),
        "{err}"
    );
    // Without --strict it is a result, with the class and the step in JSON.
    let mut j = few.to_vec();
    j.push("--json");
    let v = json(&j);
    assert_eq!(v["stability"], "collapse", "{v}");
    let step = v["stability_event"]["step"].as_u64().unwrap();
    assert!(step > 0 && step <= 60, "{v}");
    assert_eq!(v["stability_event"]["substeps_advised"], 4);
    // The advice followed: stable, and --strict passes.
    let mut ok = few.to_vec();
    ok[7] = "4";
    ok.extend(["--strict", "--json"]);
    let v = json(&ok);
    assert_eq!(v["stability"], "stable", "{v}");
    assert!(v["stability_event"].is_null());
    // A calm scene is stable.
    let v = json(&[
        "run",
        "bead_wire",
        "--steps",
        "60",
        "--backend",
        "cpu",
        "--strict",
        "--json",
    ]);
    assert_eq!(v["stability"], "stable", "{v}");
}

#[test]
fn a_bad_output_path_fails_before_the_first_step() {
    let d = dir("outputs");
    let missing = d.join("no").join("such").join("x.out");
    let missing = missing.to_str().unwrap();
    // So many steps that a run reaching the first step would not end.
    for flag in ["--save", "--picture", "--gif"] {
        let o = run(&[
            "run",
            "granular_box",
            "--steps",
            "100000000",
            "--no-progress",
            flag,
            missing,
        ]);
        let (out, err) = text(&o);
        assert!(!o.status.success());
        assert!(
            err.contains(flag) && err.contains(missing) && err.contains("does not exist"),
            "{err}"
        );
        // Nothing ran: not even the header before the first step.
        assert!(out.is_empty(), "{out}");
    }
    // Frames into a folder under a file.
    let file = d.join("a_file");
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("frames");
    let o = run(&[
        "run",
        "granular_box",
        "--steps",
        "100000000",
        "--frames",
        under.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(!o.status.success() && out.is_empty(), "{out}");
    assert!(
        err.contains("--frames") && err.contains(under.to_str().unwrap()),
        "{err}"
    );
    // An existing output is not overwritten without --force.
    let save = d.join("s.state");
    std::fs::write(&save, b"an earlier run").unwrap();
    let args = [
        "run",
        "bead_wire",
        "--steps",
        "5",
        "--backend",
        "cpu",
        "--save",
        save.to_str().unwrap(),
    ];
    let err = refused(&args);
    assert!(
        err.contains("--force") && err.contains(save.to_str().unwrap()),
        "{err}"
    );
    assert_eq!(std::fs::read(&save).unwrap(), b"an earlier run");
    let mut forced = args.to_vec();
    forced.push("--force");
    let o = run(&forced);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_ne!(std::fs::read(&save).unwrap(), b"an earlier run");
}

#[test]
fn a_run_beyond_the_memory_is_refused_with_the_figures() {
    // 1 MB for a 4096-grain box: refused before the backend is created.
    let o = bin()
        .args([
            "run",
            "granular_box",
            "--steps",
            "100000000",
            "--no-progress",
        ])
        .env("PARTICULA_MAX_MEMORY", "1000000")
        .output()
        .unwrap();
    let (out, err) = text(&o);
    assert!(!o.status.success() && out.is_empty(), "{out}");
    assert!(
        err.contains("not enough memory") && err.contains("GiB") && err.contains("--force"),
        "{err}"
    );
    // With enough it runs.
    let o = bin()
        .args([
            "run",
            "granular_box",
            "--steps",
            "2",
            "--no-progress",
            "--backend",
            "cpu",
        ])
        .env("PARTICULA_MAX_MEMORY", "100000000000")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
}

#[test]
fn suspicious_starts_are_warnings_and_strict_makes_them_errors() {
    let d = dir("suspicious");
    let f = d.join("overlap.json");
    // Particles 0 and 1 overlap by half a radius.
    std::fs::write(
        &f,
        r#"{"particles": {"positions": [[0, 1, 0], [0.15, 1, 0], [2, 1, 0]], "radius": {"uniform": 0.1}, "inv_mass": {"uniform": 1}},
            "collisions": {"enabled": true, "strategy": "sorted_cells", "cell_size": "auto"}}"#,
    )
    .unwrap();
    let f = f.to_str().unwrap();
    let o = run(&["validate", f]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("valid"), "{out}");
    assert!(
        err.contains("warning") && err.contains("particles 0 and 1 overlap by 50.0 %"),
        "{err}"
    );
    let err = refused(&["validate", f, "--strict"]);
    assert!(
        err.contains("--strict") && err.contains("particle 0"),
        "{err}"
    );
    let o = run(&[
        "run",
        f,
        "--steps",
        "100000000",
        "--strict",
        "--backend",
        "cpu",
    ]);
    let (out, err) = text(&o);
    assert!(
        !o.status.success() && out.is_empty() && err.contains("--strict"),
        "{err}"
    );
    // Not changed: the run without --strict starts from the file's state.
    let v = json(&["run", f, "--steps", "1", "--backend", "cpu", "--json"]);
    assert_eq!(v["particles"], 3);
}

/// Largest bar strain over `steps` steps of `scene` on the serial backend.
fn strain_over(scene: &particula::Scene, steps: u32) -> f64 {
    let plan = scene.validate().unwrap();
    let mut sim = particula::backend("cpu", &plan).unwrap();
    let options = particula::RunOptions {
        steps,
        sample_every: 1,
        at_rest: false,
        keep: false,
    };
    let r = particula::run_measured(sim.as_mut(), &plan, &options, None).unwrap();
    r.summary.strain_max
}

#[test]
fn tune_chooses_settings_and_writes_the_scene_and_run_target_tunes_first() {
    let d = dir("tune");
    let out = d.join("tuned.json");
    let o = run(&[
        "tune",
        "pendulum_chain",
        "--max-strain",
        "1%",
        "--duration",
        "0.5",
        "--backend",
        "cpu",
        "--no-progress",
        "--write",
        out.to_str().unwrap(),
    ]);
    let (text_out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        text_out.contains("substeps") && text_out.contains("max strain"),
        "{text_out}"
    );
    // The tuned scene meets the target when run for the calibration's time.
    let tuned = particula::Scene::from_json_file(&out).unwrap();
    let steps = (0.5 / tuned.solver.dt).ceil() as u32;
    let strain = strain_over(&tuned, steps);
    assert!(strain <= 0.01, "{strain}");
    // The built-in's own settings miss it (else the test shows nothing).
    let own = particula::scenes::builtin("pendulum_chain").unwrap();
    let strain = strain_over(&own, steps);
    assert!(strain > 0.01, "{strain}");
    // --write does not overwrite without --force.
    let err = refused(&[
        "tune",
        "pendulum_chain",
        "--max-strain",
        "1%",
        "--write",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("--force"), "{err}");
    // No target: an error that says what to give.
    let err = refused(&["tune", "pendulum_chain"]);
    assert!(err.contains("--max-strain"), "{err}");
    // run --target tunes, says so, then runs the tuned settings.
    let o = run(&[
        "run",
        "pendulum_chain",
        "--target",
        "strain=1%,duration=0.5",
        "--backend",
        "cpu",
        "--steps",
        "5",
        "--no-progress",
    ]);
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("tuned (strain ≤ 1.00 %"), "{err}");
    let plural = |n: u32, noun: &str| {
        if n == 1 {
            format!("1 {noun}")
        } else {
            format!("{n} {noun}s")
        }
    };
    let header = format!(
        "{}, {}",
        plural(tuned.solver.substeps.unwrap(), "substep"),
        plural(tuned.solver.iterations.unwrap(), "iteration")
    );
    assert!(stdout.contains(&header), "{header}: {stdout}");
}

#[test]
fn friction_and_restitution_flags_set_the_material() {
    let base = [
        "run",
        "hourglass",
        "--steps",
        "20",
        "--backend",
        "cpu",
        "--json",
    ];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        json(&a)
    };
    let plain = with(&[]);
    // Zero is the frictionless, inelastic model: the same bits, no stage.
    let zero = with(&["--friction", "0", "--restitution", "0"]);
    assert_eq!(plain["state_hash"], zero["state_hash"]);
    assert_eq!(plain["stages_run"], zero["stages_run"]);
    let rough = with(&["--friction", "0.5", "--restitution", "0.3"]);
    assert_ne!(plain["state_hash"], rough["state_hash"]);
    let stages = rough["stages_run"].as_array().unwrap();
    assert!(stages.iter().any(|s| s == "restitution"), "{stages:?}");
    // Bad values are refused naming the item, field and value.
    let err = refused(&["run", "hourglass", "--steps", "1", "--friction", "-1"]);
    for want in ["material", "static_friction", "-1"] {
        assert!(err.contains(want), "`{want}` missing: {err}");
    }
    let err = refused(&["run", "hourglass", "--steps", "1", "--restitution", "2"]);
    assert!(
        err.contains("restitution") && err.contains("[0, 1]"),
        "{err}"
    );
}
