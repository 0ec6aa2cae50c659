//! `raylab trace` and `raylab bench --kernels`: the ray-file format round trip, hostile ray files (one-line
//! errors, exit 1, no panic, no allocation for a lying header), every structure's `--hits` agreeing ray by ray,
//! the standard ray sets having the properties the Embree kit gives its files, and the exit codes.

use glam::{DVec3, Vec3};
use raylab::bench::rayfile::{self, RayRecord};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn raylab(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(args)
        .current_dir(dir)
        .env_remove("RAYLAB_MODELS")
        .output()
        .expect("run raylab")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn ok(o: &Output) -> String {
    let (out, err) = text(o);
    assert!(o.status.success(), "status {:?}\nstdout: {out}\nstderr: {err}", o.status);
    out
}

/// Fails unless `o` exited with `code` and one line on stderr, naming `expect`.
fn fails(o: &Output, code: i32, expect: &str) {
    let (out, err) = text(o);
    assert_eq!(o.status.code(), Some(code), "stdout: {out}\nstderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(err.starts_with("raylab: error: ") && err.contains(expect), "expected '{expect}' in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A bumpy closed surface of 2 × 24 × 48 triangles (a sphere with ripples), written as OBJ, with a vertex no
/// face uses (the kit's spheres are on every vertex).
fn bumpy_obj(dir: &Path) -> PathBuf {
    let (nu, nv) = (48, 24);
    let mut s = String::new();
    for j in 0..=nv {
        for i in 0..nu {
            let (th, ph) = (std::f64::consts::PI * j as f64 / nv as f64, std::f64::consts::TAU * i as f64 / nu as f64);
            let r = 1.0 + 0.08 * (5.0 * ph).sin() * (3.0 * th).sin();
            s += &format!("v {} {} {}\n", r * th.sin() * ph.cos(), r * th.cos(), r * th.sin() * ph.sin());
        }
    }
    s += "v 0 0 0\n";
    let id = |i: usize, j: usize| j * nu + i % nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            s += &format!(
                "f {} {} {}\nf {} {} {}\n",
                id(i, j),
                id(i, j + 1),
                id(i + 1, j + 1),
                id(i, j),
                id(i + 1, j + 1),
                id(i + 1, j)
            );
        }
    }
    let p = dir.join("bumpy.obj");
    std::fs::write(&p, s).unwrap();
    p
}

fn read_hits(p: &Path) -> Vec<f32> {
    std::fs::read(p).unwrap().chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect()
}

#[test]
fn ray_file_round_trip_on_disk() {
    let d = tempfile::tempdir().unwrap();
    let rays: Vec<RayRecord> = (0..1000)
        .map(|i| {
            let f = i as f32;
            RayRecord {
                origin: Vec3::new(f * 0.25, -f, 1e-30 * f),
                t_min: f * 1e-3,
                dir: Vec3::new(f.sin(), f.cos(), 0.5).normalize(),
                t_max: if i % 3 == 0 { f32::INFINITY } else { 2.0 + f },
            }
        })
        .collect();
    let p = d.path().join("r.rays");
    rayfile::write_rays(&p, &rays).unwrap();
    assert_eq!(std::fs::metadata(&p).unwrap().len(), 16 + 32 * 1000);
    assert_eq!(rayfile::read_rays(&p).unwrap(), rays);
    let t: Vec<f32> = (0..1000).map(|i| if i % 2 == 0 { f32::INFINITY } else { i as f32 }).collect();
    rayfile::write_hits(&d.path().join("h.f32"), &t).unwrap();
    assert_eq!(rayfile::read_hits(&d.path().join("h.f32"), 1000).unwrap(), t);
    // A record the reader would refuse is not written.
    let mut bad = rays.clone();
    bad[7].dir = Vec3::ZERO;
    assert!(rayfile::write_rays(&d.path().join("bad.rays"), &bad).unwrap_err().to_string().contains("ray 7"));
    assert!(!d.path().join("bad.rays").exists());
}

#[test]
fn hostile_ray_files_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let obj = bumpy_obj(p);
    let obj = obj.to_str().unwrap();
    let good = rayfile::encode_rays(&[RayRecord {
        origin: Vec3::new(0.0, 0.0, 5.0),
        t_min: 0.0,
        dir: Vec3::new(0.0, 0.0, -1.0),
        t_max: f32::INFINITY,
    }]);
    let mut lying = good[..16].to_vec();
    lying[8..16].copy_from_slice(&1_000_000_000_000u64.to_le_bytes());
    let mut holds_less = good.clone();
    holds_less[8..16].copy_from_slice(&3u64.to_le_bytes());
    let mut magic = good.clone();
    magic[0] = b'X';
    let mut nan = good.clone();
    nan[16 + 4..16 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut inf_dir = good.clone();
    inf_dir[16 + 16..16 + 20].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let mut neg_tmin = good.clone();
    neg_tmin[16 + 12..16 + 16].copy_from_slice(&(-1f32).to_le_bytes());
    let cases: &[(&str, &[u8], &str)] = &[
        ("empty", &[], "too short"),
        ("magic-only", &good[..8], "too short"),
        ("truncated", &good[..good.len() - 3], "truncated"),
        ("extra", &[&good[..], &[0u8; 5]].concat(), "after the rays"),
        ("lying", &lying, "over the limit"),
        ("holds-less", &holds_less, "needs 112 bytes"),
        ("magic", &magic, "not a ray file"),
        ("nan", &nan, "ray 0 (byte offset 16): origin"),
        ("inf-dir", &inf_dir, "direction"),
        ("neg-tmin", &neg_tmin, "tmin"),
    ];
    for (name, bytes, expect) in cases {
        let f = format!("{name}.rays");
        std::fs::write(p.join(&f), bytes).unwrap();
        fails(&raylab(&["trace", obj, "--rays", &f], p), 1, expect);
    }
    fails(&raylab(&["trace", obj, "--rays", "missing.rays"], p), 1, "cannot open");
    std::fs::create_dir(p.join("dir.rays")).unwrap();
    fails(&raylab(&["trace", obj, "--rays", "dir.rays"], p), 1, "not a regular file");
    std::fs::write(p.join("good.rays"), &good).unwrap();
    fails(&raylab(&["trace", "missing.obj", "--rays", "good.rays"], p), 1, "does not exist");
    ok(&raylab(&["trace", obj, "--rays", "good.rays", "--runs", "1", "-q"], p));
}

#[test]
fn bad_options_exit_2_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let obj = bumpy_obj(p);
    let obj = obj.to_str().unwrap();
    ok(&raylab(&["trace", obj, "--write-rays", "p.rays", "--kind", "primary", "--width", "8", "--height", "6"], p));
    let cases: &[(&[&str], &str)] = &[
        (&["--rays", "p.rays", "--accel", "octree"], "unknown acceleration structure"),
        (&["--rays", "p.rays", "--accel-param", "bins=8", "--accel", "grid"], "no structure of this run"),
        (&["--rays", "p.rays", "--accel-param", "bins"], "KEY=VALUE"),
        (&["--rays", "p.rays", "--accel-param", "bins=1"], "bins"),
        (&["--rays", "p.rays", "--runs", "0"], "--runs"),
        (&["--rays", "p.rays", "--threads", "5000"], "--threads"),
        (&["--rays", "p.rays", "--query", "nearest"], "nearest"),
        (&["--rays", "p.rays", "--radius", "1"], "--spheres"),
        (&["--rays", "p.rays", "--spheres", "--radius", "-1"], "positive"),
        (&["--rays", "p.rays", "--spheres", "--radius", "nan"], "positive"),
        (&["--rays", "p.rays", "--hits", "p.rays"], "input"),
        (&["--rays", "p.rays", "--json", "missing/j.json"], "does not exist"),
        (&["--rays", "p.rays", "--json", "o", "--hits", "o"], "also the output"),
        (&["--write-rays", "w.rays"], "--kind"),
        (&["--write-rays", "w.rays", "--kind", "primary", "--rays", "p.rays"], "cannot be used with"),
        (&["--write-rays", "w.rays", "--kind", "bounce"], "bounce"),
        (&["--write-rays", "w.rays", "--kind", "primary", "--width", "0"], "--width"),
        (&["--write-rays", "w.rays", "--kind", "primary", "--width", "65536", "--height", "65536"], "limit"),
        (&["--kind", "primary"], "--write-rays"),
        (&[], "--rays"),
        (&["--rays", "p.rays", "-D", "x=1"], "scene files"),
    ];
    for (extra, expect) in cases {
        let mut args = vec!["trace", obj];
        args.extend_from_slice(extra);
        fails(&raylab(&args, p), 2, expect);
    }
    let mut names: Vec<String> =
        std::fs::read_dir(p).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["bumpy.obj", "p.rays"]);
}

/// The three sets of the mesh, as triangles or spheres, at 40×30.
fn write_sets(p: &Path, obj: &str, spheres: bool) -> Vec<(String, Vec<RayRecord>)> {
    ["primary", "shadow", "diffuse"]
        .iter()
        .map(|kind| {
            let f = format!("{kind}-{spheres}.rays");
            let mut args = vec!["trace", obj, "--write-rays", &f, "--kind", kind, "--width", "40", "--height", "30"];
            if spheres {
                args.extend(["--spheres", "--radius", "0.05"]);
            }
            ok(&raylab(&args, p));
            (kind.to_string(), rayfile::read_rays(&p.join(&f)).unwrap())
        })
        .collect()
}

#[test]
fn written_sets_have_the_kits_properties() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let obj = bumpy_obj(p);
    let obj = obj.to_str().unwrap();
    for spheres in [false, true] {
        let sets = write_sets(p, obj, spheres);
        let primary = &sets[0].1;
        let n = 40 * 30;
        for (kind, rays) in &sets {
            assert_eq!(rays.len(), n, "{kind}");
            for r in rays {
                assert!((r.dir.length() - 1.0).abs() < 1e-6 && r.t_min == 0.0, "{kind}: {r:?}");
                assert_eq!(r.t_max == f32::INFINITY, kind != "shadow", "{kind}: {r:?}");
            }
        }
        // Primary: one eye, row-major from the top-left (x grows along a row, y falls down the rows), looking
        // down -Z (the centre pixel's ray nearly along the axis).
        assert!(primary.iter().all(|r| r.origin == primary[0].origin));
        assert!(primary[1].dir.x > primary[0].dir.x && primary[40].dir.y < primary[0].dir.y);
        assert!(primary.iter().all(|r| r.dir.z < -0.8) && primary[15 * 40 + 20].dir.z < -0.999);
        let eye = primary[0].origin;
        // The primary hits, found by brute force.
        let (rays_file, hits_file) = (format!("primary-{spheres}.rays"), format!("hits-{spheres}.f32"));
        let mut args = vec!["trace", obj, "--rays", &rays_file, "--accel", "none", "--runs", "1", "--hits", &hits_file];
        if spheres {
            args.extend(["--spheres", "--radius", "0.05"]);
        }
        ok(&raylab(&args, p));
        let t = read_hits(&p.join(&hits_file));
        let hit_pixels: Vec<usize> = (0..n).filter(|&i| t[i].is_finite()).collect();
        assert!(hit_pixels.len() > n / 10 && hit_pixels.len() < n, "{} hits", hit_pixels.len());
        // Secondary ray j starts on the primary ray of hit pixel hits[j * nhits / n] at 0.999 t.
        let light = {
            let s = &sets[1].1[0];
            s.origin.as_dvec3() + s.dir.as_dvec3() * f64::from(s.t_max)
        };
        for (kind, rays) in &sets[1..] {
            for (j, r) in rays.iter().enumerate() {
                let k = hit_pixels[j * hit_pixels.len() / n];
                let q = &primary[k];
                let expect = q.origin.as_dvec3() + q.dir.as_dvec3() * (0.999 * f64::from(t[k]));
                assert!((r.origin.as_dvec3() - expect).length() < 1e-5, "{kind} {j}: {:?} vs {expect:?}", r.origin);
                if kind == "shadow" {
                    let end = r.origin.as_dvec3() + r.dir.as_dvec3() * f64::from(r.t_max);
                    assert!(
                        (end - light).length() < 1e-4 * light.length(),
                        "shadow {j} ends at {end:?}, not {light:?}"
                    );
                }
            }
        }
        // The kit's light: above, right of and behind the eye, by the box diagonal's length.
        assert!(light.y > f64::from(eye.y) + 2.0 && light.x > f64::from(eye.x) && light.z > f64::from(eye.z));
        // Diffuse directions uniform on the sphere: mean near 0, half in each hemisphere of every axis.
        let dirs: Vec<DVec3> = sets[2].1.iter().map(|r| r.dir.as_dvec3()).collect();
        let mean = dirs.iter().copied().sum::<DVec3>() / n as f64;
        assert!(mean.length() < 4.0 * (1.0 / (3.0 * n as f64)).sqrt() * 3f64.sqrt(), "{mean:?}");
        for axis in 0..3 {
            let up = dirs.iter().filter(|d| d[axis] > 0.0).count() as f64 / n as f64;
            assert!((up - 0.5).abs() < 4.0 * (0.25 / n as f64).sqrt(), "axis {axis}: {up}");
        }
    }
}

#[test]
fn every_structure_writes_the_same_hits() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let obj = bumpy_obj(p);
    let obj = obj.to_str().unwrap();
    let names = ["none", "grid", "kdtree", "bvh", "lbvh"];
    for spheres in [false, true] {
        let sets = write_sets(p, obj, spheres);
        for (kind, rays) in &sets {
            let f = format!("{kind}-{spheres}.rays");
            let query = if kind == "shadow" { "any" } else { "closest" };
            let mut reference: Option<Vec<f32>> = None;
            for name in names {
                let h = format!("{kind}-{spheres}-{name}.f32");
                let j = format!("{kind}-{spheres}-{name}.json");
                let mut args = vec![
                    "trace", obj, "--rays", &f, "--accel", name, "--query", query, "--runs", "2", "--hits", &h,
                    "--json", &j,
                ];
                if spheres {
                    args.extend(["--spheres", "--radius", "0.05"]);
                }
                ok(&raylab(&args, p));
                let t = read_hits(&p.join(&h));
                assert_eq!(t.len(), rays.len());
                // Any-hit results carry a hit's distance, inside the ray's interval.
                for (r, &x) in rays.iter().zip(&t) {
                    assert!(x == f32::INFINITY || (x > r.t_min && x < r.t_max), "{name} {kind}: {x} outside {r:?}");
                }
                let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p.join(&j)).unwrap()).unwrap();
                assert!(v["build_ms"]["median"].as_f64().unwrap() >= 0.0);
                assert!(v["Mrays_per_s"]["median"].as_f64().unwrap() > 0.0, "{v}");
                assert_eq!(v["rays"].as_u64(), Some(rays.len() as u64));
                assert_eq!(v["hits"].as_u64(), Some(t.iter().filter(|x| x.is_finite()).count() as u64));
                match &reference {
                    None => reference = Some(t),
                    Some(r) => {
                        for (i, (&a, &b)) in r.iter().zip(&t).enumerate() {
                            assert_eq!(
                                a.is_finite(),
                                b.is_finite(),
                                "{name} {kind} spheres={spheres}: ray {i}: {a} vs {b}"
                            );
                            assert!(!a.is_finite() || (a - b).abs() <= 1e-4 * a, "{name} {kind}: ray {i}: {a} vs {b}");
                        }
                    }
                }
            }
        }
    }
    // Several structures in one run: the table compares each with the first.
    let out = ok(&raylab(
        &[
            "trace",
            obj,
            "--rays",
            "diffuse-false.rays",
            "--accel",
            "none",
            "--accel",
            "bvh",
            "--accel",
            "grid",
            "--runs",
            "1",
        ],
        p,
    ));
    assert!(out.contains("agrees with none") && out.matches("100.000%, 100.000%").count() == 2, "{out}");
}

#[test]
fn kernel_bench_runs_every_structure_on_every_set() {
    let d = tempfile::tempdir().unwrap();
    let args = [
        "bench",
        "--kernels",
        "--quick",
        "--no-models",
        "--scene",
        "random",
        "-D",
        "count=300",
        "--csv",
        "k.csv",
        "--json",
        "k.json",
    ];
    let out = ok(&raylab(&args, d.path()));
    assert!(out.contains("primary Mrays/s") && out.contains("agrees with none"), "{out}");
    let csv = std::fs::read_to_string(d.path().join("k.csv")).unwrap();
    // A line per structure and set.
    assert_eq!(csv.lines().count(), 1 + 5 * 3, "{csv}");
    for line in csv.lines().skip(1).filter(|l| !l.contains(",none,")) {
        assert!(line.ends_with(",1,1"), "agreement with brute force: {line}");
    }
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("k.json")).unwrap()).unwrap();
    assert_eq!(v["rows"].as_array().unwrap().len(), 5);
    fails(&raylab(&["bench", "--kernels", "--scaling"], d.path()), 2, "cannot be used with");
}
