//! Scattering AOVs (`output.scattering`): the colour's light that scattered once on its
//! way to the eye (`direct`) and more often (`indirect`). Each is checked against a render
//! stopped after that many scattering events (`render.max_depth`), which at one sample a
//! pixel draws the same random numbers up to there and so sums the same contributions
//! (with more, a pixel's later samples start where its longer paths left its stream):
//! under the sun (next-event estimation at the vertices) and under the fire's own flames
//! (emission gathered along the flights, with and without forced camera rays).

use super::light_groups::{colour, render};
use super::{fire_body, smoke_body, tmp};

/// `a − b`, pixel by pixel.
fn minus(a: &[[f64; 3]], b: &[[f64; 3]]) -> Vec<[f64; 3]> {
    a.iter()
        .zip(b)
        .map(|(a, b)| [0, 1, 2].map(|c| a[c] - b[c]))
        .collect()
}

/// Every pixel of `a` equals `b`'s to float rounding, relative to the pixel's colour in
/// `scale` (sums of the same contributions, taken apart or converted in another order).
fn assert_close(a: &[[f64; 3]], b: &[[f64; 3]], scale: &[[f64; 3]], what: &str) {
    for (i, ((a, b), s)) in a.iter().zip(b).zip(scale).enumerate() {
        let tol = 1e-5 * s.iter().fold(0.0f64, |m, v| m.max(v.abs())) + 1e-9;
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= tol,
                "{what}: pixel {i}: {a:?} against {b:?} (colour {s:?})"
            );
        }
    }
}

fn mean(px: &[[f64; 3]]) -> f64 {
    px.iter().map(|p| p[0] + p[1] + p[2]).sum::<f64>() / (3 * px.len()) as f64
}

/// Without emission or a visible background, under the sun and under the sky: `direct` is
/// the colour of the render of at most one scattering event, `indirect` the rest of it,
/// and every other channel keeps its bits. With the sky seen behind the smoke, the sky's
/// pixels scattered nothing. A light group named like an AOV is refused.
#[test]
fn the_scattering_aovs_split_the_sun_light_by_its_scattering_events() {
    let dir = tmp("scattering-sun");
    let body = smoke_body(&dir, "").replace(
        "[environment]\nintensity = 0.25",
        "[environment]\nintensity = 0.0\nvisible_to_camera = false",
    );
    let on = ["--spp", "1", "--set", "output.scattering=true"];
    let plain = render(&dir, &body, &on[..2]);
    let split = render(&dir, &body, &on);
    for (name, values) in &plain {
        assert_eq!(split.get(name), Some(values), "{name} changed");
    }
    for part in ["direct", "indirect"] {
        assert!(!plain.contains_key(&format!("{part}.R")));
    }
    let (all, direct, indirect) = (
        colour(&split, ""),
        colour(&split, "direct"),
        colour(&split, "indirect"),
    );
    let once = |body: &str| {
        colour(
            &render(&dir, body, &["--spp", "1", "--set", "render.max_depth=1"]),
            "",
        )
    };
    assert_close(
        &direct,
        &once(&body),
        &all,
        "sun: direct is one event's light",
    );
    assert_close(
        &indirect,
        &minus(&all, &direct),
        &all,
        "sun: indirect is the rest",
    );
    // Under the sky alone, whose single scattering only escapes from the first vertex
    // reach: a render stopped at one event (max_depth 1) traces that flight too. (Until
    // 2026-12-21 it stopped at the vertex and had none of it.)
    let sky_lit = body
        .replace(
            "intensity = 0.0
visible",
            "intensity = 0.5
visible",
        )
        .replace(
            "[sun]
direction = [-0.6, -0.5, 0.8]
intensity = 2.5
",
            "",
        );
    assert!(!sky_lit.contains("[sun]"), "{sky_lit}");
    let by_sky = render(&dir, &sky_lit, &on);
    let sky_direct = colour(&by_sky, "direct");
    let sky_all = colour(&by_sky, "");
    assert!(mean(&sky_direct) > 1e-3, "{}", mean(&sky_direct));
    assert_close(
        &sky_direct,
        &once(&sky_lit),
        &sky_all,
        "sky: direct is one event's light",
    );
    // The dense smoke scatters most of its light more than once (albedo 0.95).
    let (d, n) = (mean(&direct), mean(&indirect));
    assert!(d > 1e-3 && n > 0.5 * d, "direct {d}, indirect {n}");

    // plume info names the AOVs a shot writes.
    for (text, aovs) in [
        (body.clone(), serde_json::json!([])),
        (
            body.replace("[output]\n", "[output]\nscattering = true\n"),
            serde_json::json!(["direct", "indirect"]),
        ),
    ] {
        let s = super::shot(&dir, &text);
        let r = super::plume(&["info", "--json", s.to_str().expect("utf-8")]);
        let info: serde_json::Value = serde_json::from_slice(&r.stdout).expect("info json");
        assert_eq!(info["shots"][0]["scattering"], aovs, "{info}");
    }
    // The sky seen past the smoke never scattered: the top rows, which miss the smoke.
    let sky = smoke_body(&dir, "");
    let seen = render(&dir, &sky, &on);
    let top = 48 * 4;
    for part in ["direct", "indirect"] {
        let px = colour(&seen, part);
        assert!(
            px[..top].iter().all(|p| *p == [0.0; 3]),
            "{part} in the sky"
        );
    }
    assert!(colour(&seen, "")[..top].iter().all(|p| p[2] > 0.05));
    let named = format!(
        "{sky}\n[[light]]\nposition = [0.2, 0.0, 1.6]\nintensity = 6.0\nlight_group = \"direct\"\n"
    );
    let s = super::shot(&dir, &named);
    let r = super::plume(&[
        "render",
        s.to_str().expect("utf-8"),
        "--set",
        "output.light_groups=true",
        "--set",
        "output.scattering=true",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success()
            && err.contains("light group \"direct\"")
            && err.contains("output.scattering"),
        "{err}"
    );
}

/// The fire lit by its flames alone, emission gathered at the flights' tentative
/// collisions: the light that scattered at most once (the colour less `indirect`) is the
/// render of at most one scattering event. With forced camera rays (the shipped shots'
/// choice, the camera ray ratio-tracked) and without.
#[test]
fn the_scattering_aovs_split_the_flames_light_by_its_scattering_events() {
    let dir = tmp("scattering-fire");
    let body = fire_body(&dir, 1, "delta", "collision").replace(
        "[environment]\nintensity = 0.25",
        "[environment]\nintensity = 0.0\nvisible_to_camera = false",
    );
    for rays in ["forced", "analog"] {
        let rays = format!("render.camera_rays={rays}");
        let depth = |d: u32| {
            let d = format!("render.max_depth={d}");
            colour(
                &render(&dir, &body, &["--spp", "1", "--set", &rays, "--set", &d]),
                "",
            )
        };
        let split = render(
            &dir,
            &body,
            &[
                "--spp",
                "1",
                "--set",
                &rays,
                "--set",
                "output.scattering=true",
            ],
        );
        let (all, direct, indirect) = (
            colour(&split, ""),
            colour(&split, "direct"),
            colour(&split, "indirect"),
        );
        let unscattered = minus(&minus(&all, &direct), &indirect);
        let at_most_once = minus(&all, &indirect);
        assert_close(
            &at_most_once,
            &depth(1),
            &all,
            &format!("{rays}: at most one event"),
        );
        let (u, d, n) = (mean(&unscattered), mean(&direct), mean(&indirect));
        assert!(u > 1e-3 && d > 1e-3 * u && n > 0.0, "{rays}: {u} {d} {n}");
    }
}

/// A point light in the smoke under regular tracking with equi-angular sampling, whose
/// points along each flight scatter the light once more than the flight's own light: the
/// light that scattered once is the render of at most one scattering event, which leaves
/// out the points on its last flight.
#[test]
fn equi_angular_points_count_as_one_more_scattering_event() {
    let dir = tmp("scattering-equiangular");
    let body = smoke_body(
        &dir,
        "tracking = \"regular\"\nlight_sampling = \"equiangular\"",
    )
    .replace(
        "[environment]\nintensity = 0.25",
        "[environment]\nintensity = 0.0\nvisible_to_camera = false",
    )
    .replace(
        "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5\n",
        "[[light]]\nposition = [1.48, 1.0, 1.3]\nintensity = 2.0\n",
    );
    assert!(
        body.contains("[[light]]") && !body.contains("[sun]"),
        "{body}"
    );
    let split = render(
        &dir,
        &body,
        &["--spp", "1", "--set", "output.scattering=true"],
    );
    let (all, direct, indirect) = (
        colour(&split, ""),
        colour(&split, "direct"),
        colour(&split, "indirect"),
    );
    let once = render(&dir, &body, &["--spp", "1", "--set", "render.max_depth=1"]);
    assert_close(
        &direct,
        &colour(&once, ""),
        &all,
        "direct is one event's light",
    );
    assert_close(
        &indirect,
        &minus(&all, &direct),
        &all,
        "indirect is the rest",
    );
    let (d, n) = (mean(&direct), mean(&indirect));
    assert!(d > 1e-3 && n > 0.1 * d, "direct {d}, indirect {n}");
}
