//! Light-group AOVs (`output.light_groups`): the sky, sun and point-light parts of the
//! colour, which with the emission sum to it, leave every other channel as it was, and are
//! each the render of that light alone (agreement with independent renders); and a
//! volume's emission in a group of its own, bit for bit what the emission AOV held, on
//! every estimator's route.

use super::{assert_blocks_agree, block_stats_from, exr_channels, fire_body, plume, shot, tmp};
use std::collections::HashMap;
use std::path::Path;

/// The fire test shot (flames and a dim sky) with a sun and a point light besides, at `seed`.
fn lit_fire(dir: &Path, seed: u64) -> String {
    fire_body(dir, seed, "delta", "fnee")
        + "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5\n\
           [[light]]\nposition = [0.2, 0.0, 1.6]\nintensity = 6.0\n"
}

/// Renders `body` to `dir/out.exr` with `extra` flags: every channel.
pub(super) fn render(dir: &Path, body: &str, extra: &[&str]) -> HashMap<String, Vec<f32>> {
    let s = shot(dir, body);
    // No earlier render's file is read as this one's.
    let _ = std::fs::remove_file(dir.join("out.exr"));
    let mut args = vec!["render", s.to_str().expect("utf-8")];
    args.extend_from_slice(extra);
    let r = plume(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    exr_channels(&dir.join("out.exr"))
}

/// The RGB of the channels `PREFIX.R/G/B` (the colour itself for an empty prefix).
pub(super) fn colour(channels: &HashMap<String, Vec<f32>>, prefix: &str) -> Vec<[f64; 3]> {
    let name = |c: &str| {
        if prefix.is_empty() {
            c.to_string()
        } else {
            format!("{prefix}.{c}")
        }
    };
    let [r, g, b] = ["R", "G", "B"].map(|c| {
        channels
            .get(&name(c))
            .unwrap_or_else(|| panic!("no channel {}", name(c)))
    });
    (0..r.len())
        .map(|i| [r[i], g[i], b[i]].map(f64::from))
        .collect()
}

const GROUPS: [&str; 4] = ["sky", "sun", "lights", "emission"];

#[test]
fn light_groups_sum_to_the_colour_and_leave_every_other_channel_as_it_was() {
    let dir = tmp("light-groups-sum");
    let body = lit_fire(&dir, 1);
    let plain = render(&dir, &body, &[]);
    let grouped = render(&dir, &body, &["--set", "output.light_groups=true"]);
    for (name, values) in &plain {
        assert_eq!(
            grouped.get(name),
            Some(values),
            "{name} changed with light groups"
        );
    }
    assert!(GROUPS[..3]
        .iter()
        .all(|g| !plain.contains_key(&format!("{g}.R"))));
    let whole = colour(&grouped, "");
    let parts: Vec<Vec<[f64; 3]>> = GROUPS.iter().map(|g| colour(&grouped, g)).collect();
    for (i, w) in whole.iter().enumerate() {
        for c in 0..3 {
            let sum: f64 = parts.iter().map(|p| p[i][c]).sum();
            assert!(
                (sum - w[c]).abs() <= 1e-5 * w[c].abs() + 1e-6,
                "pixel {i} channel {c}: the groups sum to {sum}, the colour is {}",
                w[c]
            );
        }
    }
    // Each light lights the frame: every group carries a share of it.
    let total: f64 = whole.iter().map(|p| p[1]).sum();
    for (g, p) in GROUPS.iter().zip(&parts) {
        let share = p.iter().map(|p| p[1]).sum::<f64>() / total;
        assert!(share > 0.02, "{g} carries {share} of the frame's green");
    }
}

#[test]
fn each_light_group_is_the_render_of_that_light_alone() {
    let dir = tmp("light-groups-alone");
    let seeds = 1..=6u64;
    let grouped: Vec<HashMap<String, Vec<f32>>> = seeds
        .clone()
        .map(|seed| {
            render(
                &dir,
                &lit_fire(&dir, seed),
                &["--set", "output.light_groups=true"],
            )
        })
        .collect();
    // The shot with every light but one taken out (the flames' emission too: its table goes,
    // so its camera rays are analog, an estimator of its own).
    let sun = "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5\n";
    let light = "[[light]]\nposition = [0.2, 0.0, 1.6]\nintensity = 6.0\n";
    let sky = "[environment]\nintensity = 0.25";
    let alone = |seed: u64, keep: &str| {
        let body = lit_fire(&dir, seed);
        let emission = body
            .find("[emission]")
            .and_then(|a| {
                body[a..]
                    .find("[output]")
                    .map(|b| body[a..a + b].to_string())
            })
            .expect("an [emission] table before [output]");
        let mut body = body.replace(&emission, "");
        for (name, text) in [("sun", sun), ("lights", light)] {
            if name != keep {
                body = body.replace(text, "");
            }
        }
        if keep != "sky" {
            body = body.replace(sky, "[environment]\nintensity = 0.0");
        }
        body
    };
    for g in &GROUPS[..3] {
        let aov: Vec<Vec<[f64; 3]>> = grouped.iter().map(|c| colour(c, g)).collect();
        let own: Vec<Vec<[f64; 3]>> = seeds
            .clone()
            .map(|seed| colour(&render(&dir, &alone(seed, g), &[]), ""))
            .collect();
        for rgb in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
            assert_blocks_agree(
                &block_stats_from(&aov, rgb),
                &block_stats_from(&own, rgb),
                &format!("{g} alone ({rgb:?})"),
            );
        }
    }
}

#[test]
fn an_environment_maps_light_is_the_sky_group() {
    // The smoke shot lit by a lat-long map (a bright band and a dim rest: its NEE and the
    // escapes' phase sampling are balance-weighted) and the sun: the sky group against a
    // render by the map alone.
    let dir = tmp("light-groups-map");
    let map = dir.join("band.exr");
    exr::prelude::write_rgb_file(&map, 64, 32, |_x, y| {
        if (10..14).contains(&y) {
            (4.0f32, 3.0f32, 2.0f32)
        } else {
            (0.05, 0.05, 0.08)
        }
    })
    .expect("write map");
    let body = |seed: u64, sun: bool| {
        let b = super::smoke_body(&dir, &format!("seed = {seed}")).replace(
            "[environment]\nintensity = 0.25",
            &format!(
                "[environment]\nintensity = 0.0\nmap = \"{}\"",
                map.display()
            ),
        );
        if sun {
            b
        } else {
            b.replace(
                "[sun]\ndirection = [-0.6, -0.5, 0.8]\nintensity = 2.5\n",
                "",
            )
        }
    };
    assert!(!body(1, false).contains("[sun]") && body(1, true).contains("map = "));
    let grouped: Vec<HashMap<String, Vec<f32>>> = (1..=6)
        .map(|seed| {
            render(
                &dir,
                &body(seed, true),
                &["--set", "output.light_groups=true"],
            )
        })
        .collect();
    let sky: Vec<Vec<[f64; 3]>> = grouped.iter().map(|c| colour(c, "sky")).collect();
    let alone: Vec<Vec<[f64; 3]>> = (1..=6)
        .map(|seed| colour(&render(&dir, &body(seed, false), &[]), ""))
        .collect();
    for rgb in [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] {
        assert_blocks_agree(
            &block_stats_from(&sky, rgb),
            &block_stats_from(&alone, rgb),
            &format!("the map alone ({rgb:?})"),
        );
    }
    // The sun lights the smoke too: its part is in its own group.
    let (whole, sun) = (colour(&grouped[0], ""), colour(&grouped[0], "sun"));
    let share = sun.iter().map(|p| p[1]).sum::<f64>() / whole.iter().map(|p| p[1]).sum::<f64>();
    assert!(share > 0.05, "the sun carries {share}");
}

#[test]
fn named_light_groups_split_the_groups_by_kind_and_leave_the_colour() {
    // The sun and the point light in group `key`, a second point light in `rim`: the key's
    // AOV is the sun's and the first light's parts, the rim's the second light's, summed
    // path by path, so with the sky they add up to the groups by kind; the colour and every
    // other channel keep their bits.
    let dir = tmp("light-groups-named");
    let rim = "[[light]]\nposition = [2.6, 2.8, 1.2]\nintensity = 4.0\n";
    let by_kind = render(
        &dir,
        &(lit_fire(&dir, 2) + rim),
        &["--set", "output.light_groups=true"],
    );
    let named = render(
        &dir,
        &(lit_fire(&dir, 2) + rim + "light_group = \"rim\"\n"),
        &[
            "--set",
            "output.light_groups=true",
            "--set",
            "sun.light_group=\"key\"",
            "--set",
            "light.0.light_group=\"key\"",
        ],
    );
    let prefixes = |c: &HashMap<String, Vec<f32>>| {
        let mut p: Vec<String> = c
            .keys()
            .filter_map(|k| k.strip_suffix(".R").map(String::from))
            .collect();
        p.sort();
        p
    };
    assert_eq!(prefixes(&named), ["emission", "key", "rim", "sky"]);
    assert_eq!(prefixes(&by_kind), ["emission", "lights", "sky", "sun"]);
    for (name, values) in &named {
        if let Some(v) = by_kind.get(name) {
            assert_eq!(v, values, "{name} changed with named groups");
        }
    }
    let sum = |c: &HashMap<String, Vec<f32>>, groups: &[&str]| {
        let parts: Vec<Vec<[f64; 3]>> = groups.iter().map(|g| colour(c, g)).collect();
        (0..parts[0].len())
            .map(|i| std::array::from_fn::<f64, 3, _>(|k| parts.iter().map(|p| p[i][k]).sum()))
            .collect::<Vec<_>>()
    };
    let (a, b) = (
        sum(&named, &["key", "rim"]),
        sum(&by_kind, &["sun", "lights"]),
    );
    for (i, (a, b)) in a.iter().zip(&b).enumerate() {
        for k in 0..3 {
            assert!(
                (a[k] - b[k]).abs() <= 1e-5 * (a[k].abs() + b[k].abs()) + 1e-6,
                "pixel {i}: key + rim {} vs sun + lights {}",
                a[k],
                b[k]
            );
        }
    }
    // `plume info` lists the groups in the shot's order, after the emission.
    let out = dir.join("out.exr");
    let info = plume(&["info", out.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("emission.B sky.R sky.G sky.B key.R key.G key.B rim.R rim.G rim.B samples"),
        "{text}"
    );
    // The rim light lights the fire from the other side: its group carries a share.
    let (whole, rim) = (colour(&named, ""), colour(&named, "rim"));
    let share = rim.iter().map(|p| p[1]).sum::<f64>() / whole.iter().map(|p| p[1]).sum::<f64>();
    assert!(share > 0.01, "the rim carries {share}");
}

#[test]
fn light_group_names_are_checked() {
    let dir = tmp("light-groups-names");
    let many: String = (0..8)
        .map(|i| {
            format!(
                "[[light]]\nposition = [0.2, 0.0, 1.6]\nintensity = 1.0\nlight_group = \"g{i}\"\n"
            )
        })
        .collect();
    // The fire's sky, sun and light, and eight more: the ninth group is light 7's.
    let nine = dir.join("nine");
    std::fs::create_dir_all(&nine).expect("dir");
    let s9 = shot(&nine, &(lit_fire(&dir, 1) + &many));
    let s = shot(&dir, &lit_fire(&dir, 1));
    let s = s.to_str().expect("utf-8");
    let smoke_dir = dir.join("smoke");
    std::fs::create_dir_all(&smoke_dir).expect("dir");
    let smoke = super::smoke_shot(&smoke_dir, "");
    let smoke = smoke.to_str().expect("utf-8");
    for (args, want) in [
        (
            vec!["render", s, "--set", "sun.light_group=\"emission\""],
            "sun.light_group must be letters, digits and _",
        ),
        (
            vec!["render", s, "--set", "light.0.light_group=\"key light\""],
            "light 1: light_group must be letters, digits and _",
        ),
        (
            vec!["render", s9.to_str().expect("utf-8")],
            "light 7: light_group \"g5\" is the shot's light group 9: plume renders at most 8",
        ),
        (
            vec!["render", s, "--set", "volume.light_group=\"emission\""],
            "volume.light_group must be letters, digits and _",
        ),
        (
            vec!["render", smoke, "--set", "volume.light_group=\"fire\""],
            "volume.light_group \"fire\" names the group of the volume's emission, but the \
             shot has no [emission]",
        ),
    ] {
        let r = plume(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            r.status.code() == Some(1) && err.contains(want) && !err.contains("panicked"),
            "{want}: {err}"
        );
    }
}

/// The lit fire shot with a second fire behind it to the right (`[[instance]]`), the
/// first's emission in light group `left` and the second's in `right` when named.
fn two_fires(dir: &Path, left: Option<&str>, right: Option<&str>) -> String {
    let body = lit_fire(dir, 1);
    let fire = plume_tests::data().join("fire/fluid_data_0024.vdb");
    let group = |g: Option<&str>| g.map_or(String::new(), |g| format!("light_group = \"{g}\"\n"));
    let body = body.replacen("[volume]\n", &format!("[volume]\n{}", group(left)), 1);
    assert!(body.contains("[volume]\n"), "{body}");
    body + &format!(
        "[[instance]]\nfile = \"{}\"\nvoxel_center = \"cell\"\ntranslate = [1.1, 1.6, 0.0]\n{}",
        fire.display(),
        group(right)
    )
}

#[test]
fn a_volumes_light_group_takes_its_emission_and_only_its_own() {
    // Two fires: none named, the first named, both named. Where the emission goes does not
    // change what a path samples, so each group is bit for bit the emission it took.
    let dir = tmp("light-groups-volumes");
    let on = ["--set", "output.light_groups=true"];
    let none = render(&dir, &two_fires(&dir, None, None), &on);
    let one = render(&dir, &two_fires(&dir, Some("left"), None), &on);
    let both = render(&dir, &two_fires(&dir, Some("left"), Some("right")), &on);
    assert_eq!(one["left.R"], both["left.R"]);
    for c in ["R", "G", "B"] {
        let (l, e) = (format!("left.{c}"), format!("emission.{c}"));
        assert_eq!(one[&l], both[&l], "{l}");
        assert_eq!(
            one[&e],
            both[&format!("right.{c}")],
            "{c}: the second fire's emission"
        );
        assert!(both[&e].iter().all(|&v| v == 0.0), "{e} holds no fire's");
        for g in ["sky", "sun", "lights"] {
            let n = format!("{g}.{c}");
            assert_eq!((&none[&n], &one[&n]), (&both[&n], &both[&n]), "{n}");
        }
    }
    for n in ["samples", "lookups"] {
        assert_eq!((&none[n], &one[n]), (&both[n], &both[n]), "{n}");
    }
    // The two groups are the emission of both; the groups and what emission is left, the
    // colour.
    let (emission, left, right) = (
        colour(&none, "emission"),
        colour(&both, "left"),
        colour(&both, "right"),
    );
    let whole = colour(&both, "");
    let parts: Vec<Vec<[f64; 3]>> = ["sky", "sun", "lights", "left", "right", "emission"]
        .iter()
        .map(|g| colour(&both, g))
        .collect();
    for i in 0..whole.len() {
        for c in 0..3 {
            let e = emission[i][c];
            let split = left[i][c] + right[i][c];
            assert!(
                (split - e).abs() <= 1e-5 * e.abs() + 1e-6,
                "pixel {i}: {split} vs {e}"
            );
            let sum: f64 = parts.iter().map(|p| p[i][c]).sum();
            let w = whole[i][c];
            assert!(
                (sum - w).abs() <= 1e-5 * w.abs() + 1e-6,
                "pixel {i}: {sum} vs {w}"
            );
        }
    }
    // Each fire gives a share of the frame's emission.
    let total: f64 = emission.iter().map(|p| p[1]).sum();
    for (g, p) in [("left", &left), ("right", &right)] {
        let share = p.iter().map(|p| p[1]).sum::<f64>() / total;
        assert!(share > 0.1, "{g} carries {share} of the emission");
    }
    // Without the groups' AOVs, every fire's emission stays in the emission AOV.
    let off = render(&dir, &two_fires(&dir, Some("left"), Some("right")), &[]);
    for c in ["R", "G", "B"] {
        let e = format!("emission.{c}");
        assert_eq!(off[&e], none[&e], "{e}");
    }
    assert!(!off.contains_key("left.R"));
}

#[test]
fn every_emission_estimator_puts_a_named_volumes_emission_in_its_group() {
    // Each estimator gathers emission on its own route: on every one, the fire's group is
    // bit for bit what the emission AOV held without it, and the AOV keeps none.
    let dir = tmp("light-groups-estimators");
    let on = ["--set", "output.light_groups=true"];
    for (tracking, estimator) in [
        ("delta", "collision"),
        ("delta", "nee"),
        ("delta", "fnee"),
        ("regular", "line"),
        ("regular", "line_nee"),
        ("regular", "line_fnee"),
    ] {
        let body = fire_body(&dir, 3, tracking, estimator);
        let named = body.replacen("[volume]\n", "[volume]\nlight_group = \"fire\"\n", 1);
        let (plain, grouped) = (render(&dir, &body, &on), render(&dir, &named, &on));
        for c in ["R", "G", "B"] {
            let e = format!("emission.{c}");
            assert_eq!(grouped[&format!("fire.{c}")], plain[&e], "{estimator}: {c}");
            assert!(grouped[&e].iter().all(|&v| v == 0.0), "{estimator}: {e}");
        }
        assert!(plain["emission.G"].iter().any(|&v| v > 0.0), "{estimator}");
    }
    // Spectral tracking's own route, in the shipped chromatic fire, by itself and with
    // hero-wavelength MIS.
    let out = dir.join("soot.exr");
    let soot = |spectral: &str, group: bool| {
        let _ = std::fs::remove_file(&out);
        let mut args = vec![
            "render",
            "data/shots/fire_soot.toml",
            "-o",
            out.to_str().expect("utf-8"),
            "--spp",
            "2",
            "--set",
            "camera.width=40",
            "--set",
            "camera.height=50",
            "--set",
            "output.light_groups=true",
            "--set",
        ];
        let spectral = format!("render.spectral=\"{spectral}\"");
        args.push(&spectral);
        if group {
            args.extend(["--set", "volume.light_group=\"fire\""]);
        }
        let r = plume(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        exr_channels(&out)
    };
    for spectral in ["history", "hero"] {
        let (plain, grouped) = (soot(spectral, false), soot(spectral, true));
        for c in ["R", "G", "B"] {
            let e = format!("emission.{c}");
            assert_eq!(grouped[&format!("fire.{c}")], plain[&e], "{spectral}: {c}");
            assert!(grouped[&e].iter().all(|&v| v == 0.0), "{spectral}: {e}");
        }
        assert!(plain["emission.G"].iter().any(|&v| v > 0.0), "{spectral}");
    }
}
