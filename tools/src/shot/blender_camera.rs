//! A Blender camera in a shot: `camera.matrix_world` (the camera object's world matrix, as
//! Blender's Python prints `camera.matrix_world`) in place of `eye`, `look_at` and `up`, and
//! `camera.focal_length` with the sensor (`sensor_width`, `sensor_height`, `sensor_fit`) in
//! place of `fov`. They are turned into plume's look-at camera before the shot is read, so
//! the shot as rendered (the EXR's `plume/shot`) has the look-at form.
//!
//! Blender's conventions (the Blender manual, "Cameras" and "Object Properties"):
//! - `matrix_world` takes camera space to world space, column vectors, translation in the
//!   last column; the camera looks along its local −Z with +Y up. A scale on the camera
//!   object does not change what it sees.
//! - The field of view is `2 atan(sensor / (2 · focal_length))` across the image side the
//!   sensor fits: `auto` (the default) fits `sensor_width` to the longer side, `horizontal`
//!   fits `sensor_width` to the width, `vertical` fits `sensor_height` to the height.
//!   plume's `fov` is the vertical one.
//! - `shift_x` and `shift_y` move the film in its plane in units of the side the sensor
//!   fits (Blender's `BKE_camera_params_compute_viewplane`: the shift times the fitted
//!   side's pixels); plume's `camera.shift` is in units of the longer side, Blender's under
//!   `auto`.
//! - The f-number is the focal length over the entrance pupil's diameter, so
//!   `aperture_fstop` N with a lens of f mm is a thin lens of radius f / (2N) mm, in metres
//!   `f · 10⁻³ / (2N)` world units (Blender's default unit scale: a unit is a metre), what
//!   Cycles takes `dof.aperture_fstop` to. The aperture's `aperture_blades` and
//!   `aperture_rotation` are plume's own keys of those names.

use glam::{DMat3, DVec3};

/// Blender's default sensor: 36 × 24 mm.
const SENSOR_WIDTH: f64 = 36.0;
const SENSOR_HEIGHT: f64 = 24.0;
/// Blender's default depth-of-field focus distance (m): where `look_at` is put along the
/// view, so that a lens without `focus_distance` focuses where Blender's would.
const FOCUS_DISTANCE: f64 = 10.0;

/// The keys this module reads from `[camera]`.
const MATRIX: &str = "matrix_world";
const FOCAL: &str = "focal_length";
const SENSOR: [&str; 3] = ["sensor_width", "sensor_height", "sensor_fit"];
const SHIFT: [&str; 2] = ["shift_x", "shift_y"];
const FSTOP: &str = "aperture_fstop";

/// Whether the shot's `[camera]` uses Blender's keys.
pub(super) fn present(table: &toml::Table) -> bool {
    let Some(toml::Value::Table(c)) = table.get("camera") else {
        return false;
    };
    c.contains_key(MATRIX)
        || c.contains_key(FOCAL)
        || SENSOR
            .iter()
            .chain(&SHIFT)
            .chain(&[FSTOP])
            .any(|k| c.contains_key(*k))
}

/// Replaces Blender's camera keys in `table` by `eye`, `look_at`, `up` and `fov`, or says
/// which key is wrong (the message starts with its dotted name).
pub(super) fn resolve(table: &mut toml::Table) -> Result<(), String> {
    let Some(toml::Value::Table(c)) = table.get_mut("camera") else {
        return Ok(());
    };
    if let Some(m) = c.remove(MATRIX) {
        for key in ["eye", "look_at", "up"] {
            if c.contains_key(key) {
                return Err(format!(
                    "camera.{key} and camera.{MATRIX} both place the camera: give one"
                ));
            }
        }
        let focus = c.get("focus_distance").and_then(number);
        let (eye, look_at, up) = view(&matrix(&m)?, focus.unwrap_or(FOCUS_DISTANCE))?;
        c.insert("eye".into(), vec3(eye));
        c.insert("look_at".into(), vec3(look_at));
        c.insert("up".into(), vec3(up));
    }
    let sensor: Vec<(&str, toml::Value)> = SENSOR
        .iter()
        .filter_map(|k| c.remove(*k).map(|v| (*k, v)))
        .collect();
    let get = |key: &str| sensor.iter().find(|(k, _)| *k == key).map(|(_, v)| v);
    let fit = match get("sensor_fit") {
        None => "auto",
        Some(v) => v
            .as_str()
            .filter(|f| ["auto", "horizontal", "vertical"].contains(f))
            .ok_or("camera.sensor_fit must be auto, horizontal or vertical")?,
    };
    let pixels = |key: &str| c.get(key).and_then(toml::Value::as_integer).unwrap_or(1) as f64;
    let (w, h) = (pixels("width"), pixels("height"));
    let shifts: Vec<(&str, toml::Value)> = SHIFT
        .iter()
        .filter_map(|k| c.remove(*k).map(|v| (*k, v)))
        .collect();
    if !shifts.is_empty() {
        if c.contains_key("shift") {
            return Err(
                "camera.shift and camera.shift_x or shift_y both shift the lens: give one".into(),
            );
        }
        let mut xy = [0.0; 2];
        for (key, v) in &shifts {
            let s = number(v)
                .filter(|s| s.is_finite())
                .ok_or_else(|| format!("camera.{key} must be a finite number"))?;
            xy[usize::from(*key == "shift_y")] = s * fitted_side(fit, w, h) / w.max(h);
        }
        c.insert(
            "shift".into(),
            toml::Value::Array(xy.map(toml::Value::Float).into()),
        );
    }
    let fstop = c.remove(FSTOP);
    let Some(focal) = c.remove(FOCAL) else {
        let first = sensor.first().map(|(k, _)| *k);
        if let Some(key) = first.or(fstop.as_ref().map(|_| FSTOP)) {
            return Err(format!("camera.{key} is read only with camera.{FOCAL}"));
        }
        return Ok(());
    };
    if c.contains_key("fov") {
        return Err(format!(
            "camera.fov and camera.{FOCAL} both set the field of view: give one"
        ));
    }
    let mm = |key: &str| format!("camera.{key} must be a positive number of millimetres");
    let focal = positive(&focal, || mm(FOCAL))?;
    let size = |key: &str, default: f64| -> Result<f64, String> {
        get(key).map_or(Ok(default), |v| positive(v, || mm(key)))
    };
    let (sw, sh) = (
        size("sensor_width", SENSOR_WIDTH)?,
        size("sensor_height", SENSOR_HEIGHT)?,
    );
    if let Some(n) = fstop {
        if c.contains_key("aperture_radius") {
            return Err(format!(
                "camera.aperture_radius and camera.{FSTOP} both size the lens: give one"
            ));
        }
        let n = positive(&n, || format!("camera.{FSTOP} must be a positive f-number"))?;
        c.insert(
            "aperture_radius".into(),
            toml::Value::Float(focal * 1e-3 / (2.0 * n)),
        );
    }
    c.insert(
        "fov".into(),
        toml::Value::Float(vertical_fov(focal, sw, sh, fit, w, h)),
    );
    Ok(())
}

/// The side, in pixels, of a `w × h` image that a sensor fitted by `fit` spans.
fn fitted_side(fit: &str, w: f64, h: f64) -> f64 {
    match fit {
        "horizontal" => w,
        "vertical" => h,
        _ => w.max(h),
    }
}

/// plume's (vertical) field of view, degrees, of a lens of `focal` mm on a `sw × sh` mm
/// sensor fitted by `fit` to a `w × h` image.
fn vertical_fov(focal: f64, sw: f64, sh: f64, fit: &str, w: f64, h: f64) -> f64 {
    let half = match fit {
        "vertical" => 0.5 * sh / focal,
        "horizontal" => 0.5 * sw / focal * h / w,
        // auto: the sensor width spans the longer side.
        _ if w >= h => 0.5 * sw / focal * h / w,
        _ => 0.5 * sw / focal,
    };
    (2.0 * half.atan()).to_degrees()
}

/// The eye, a point `distance` along the view and the up vector of a camera-to-world
/// matrix (rows), or why it is not a camera's.
fn view(m: &[[f64; 4]; 4], distance: f64) -> Result<(DVec3, DVec3, DVec3), String> {
    let bad = |why: &str| {
        Err(format!(
            "camera.{MATRIX} must be a camera's world matrix, a rotation and a translation (a \
             uniform or per-axis scale is allowed): {why}"
        ))
    };
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return bad("a value is not finite");
    }
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return bad("its last row is not [0, 0, 0, 1]");
    }
    let column = |j: usize| DVec3::new(m[0][j], m[1][j], m[2][j]);
    let axes = [column(0), column(1), column(2)];
    if axes.iter().any(|a| a.length() < 1e-12) {
        return bad("an axis is zero");
    }
    let [x, y, z] = axes.map(DVec3::normalize);
    if x.dot(y).abs() > 1e-4 || y.dot(z).abs() > 1e-4 || z.dot(x).abs() > 1e-4 {
        return bad("its axes are not at right angles (a shear)");
    }
    if DMat3::from_cols(x, y, z).determinant() < 0.0 {
        return bad("it mirrors");
    }
    let eye = column(3);
    Ok((eye, eye - z * distance, y))
}

/// `v` as a finite positive number, or the error `why` says.
fn positive(v: &toml::Value, why: impl FnOnce() -> String) -> Result<f64, String> {
    number(v)
        .filter(|x| x.is_finite() && *x > 0.0)
        .ok_or_else(why)
}

/// A 4 × 4 matrix given as four rows of four numbers.
fn matrix(v: &toml::Value) -> Result<[[f64; 4]; 4], String> {
    let bad = || format!("camera.{MATRIX} must be four rows of four numbers, as Blender prints it");
    let rows = v.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
    let mut m = [[0.0; 4]; 4];
    for (row, r) in m.iter_mut().zip(rows) {
        let r = r.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
        for (x, v) in row.iter_mut().zip(r) {
            *x = number(v).ok_or_else(bad)?;
        }
    }
    Ok(m)
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn vec3(v: DVec3) -> toml::Value {
    toml::Value::Array(v.to_array().map(toml::Value::Float).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blender's camera-to-world matrix of a camera at `eye` looking at `target` with `up`
    /// (what `to_track_quat("-Z", "Y")` builds): columns right, up, backward, eye.
    fn blender_matrix(eye: DVec3, target: DVec3, up: DVec3, scale: f64) -> [[f64; 4]; 4] {
        let f = (target - eye).normalize();
        let r = f.cross(up).normalize();
        let u = r.cross(f);
        let cols = [r * scale, u * scale, -f * scale, eye];
        let mut m = [[0.0, 0.0, 0.0, 1.0]; 4];
        for (i, row) in m.iter_mut().take(3).enumerate() {
            *row = [cols[0][i], cols[1][i], cols[2][i], cols[3][i]];
        }
        m[3] = [0.0, 0.0, 0.0, 1.0];
        m
    }

    #[test]
    fn a_blender_matrix_gives_back_the_look_at_it_was_built_from() {
        let (eye, target) = (DVec3::new(1.48, -3.2, 1.6), DVec3::new(1.48, 1.48, 1.35));
        let up = DVec3::Z;
        for scale in [1.0, 2.5] {
            let m = blender_matrix(eye, target, up, scale);
            let (e, l, u) = view(&m, 10.0).expect("a camera");
            assert!((e - eye).length() < 1e-12);
            let want = (target - eye).normalize();
            assert!(((l - e) / 10.0 - want).length() < 1e-12, "{l}");
            // Up is the image's up: the given up made square to the view.
            assert!(u.dot(want).abs() < 1e-12 && u.dot(up) > 0.99, "{u}");
        }
        let mut mirrored = blender_matrix(eye, target, up, 1.0);
        for row in mirrored.iter_mut().take(3) {
            row[0] = -row[0];
        }
        assert!(view(&mirrored, 10.0).unwrap_err().contains("mirrors"));
        let mut sheared = blender_matrix(eye, target, up, 1.0);
        sheared[0][1] += 0.3;
        assert!(view(&sheared, 10.0).unwrap_err().contains("shear"));
    }

    #[test]
    fn the_field_of_view_is_blenders() {
        // Blender's default camera: 50 mm on a 36 mm sensor shows 39.6° across the longer
        // side (its Field of View field).
        let across = (2.0 * (18.0f64 / 50.0).atan()).to_degrees();
        assert!((across - 39.5978).abs() < 1e-4, "{across}");
        // Portrait under auto: the height is the longer side.
        assert!((vertical_fov(50.0, 36.0, 24.0, "auto", 320.0, 400.0) - across).abs() < 1e-12);
        // Landscape under auto: the width takes the 36 mm, the height 36 · 320/400.
        let v = vertical_fov(50.0, 36.0, 24.0, "auto", 400.0, 320.0);
        let want = (2.0 * (18.0f64 * 0.8 / 50.0).atan()).to_degrees();
        assert!((v - want).abs() < 1e-12, "{v}");
        assert_eq!(
            v,
            vertical_fov(50.0, 36.0, 24.0, "horizontal", 400.0, 320.0)
        );
        let v = vertical_fov(50.0, 36.0, 24.0, "vertical", 400.0, 320.0);
        assert!((v - (2.0 * (12.0f64 / 50.0).atan()).to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn blender_keys_become_a_look_at_camera_and_conflicts_are_named() {
        let m = blender_matrix(
            DVec3::new(0.0, -5.0, 1.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::Z,
            1.0,
        );
        let rows: Vec<String> = m.iter().map(|r| format!("{r:?}")).collect();
        let text = format!(
            "[camera]\nmatrix_world = [{}]\nfocal_length = 35\nwidth = 200\nheight = 100\n",
            rows.join(", ")
        );
        let mut t: toml::Table = text.parse().expect("toml");
        assert!(present(&t));
        resolve(&mut t).expect("resolves");
        let c = t["camera"].as_table().expect("camera");
        assert!(!c.contains_key(MATRIX) && !c.contains_key(FOCAL));
        let get = |k: &str| -> Vec<f64> {
            c[k].as_array()
                .expect("array")
                .iter()
                .filter_map(number)
                .collect()
        };
        assert_eq!(get("eye"), vec![0.0, -5.0, 1.0]);
        let l = get("look_at");
        assert!((l[1] - 5.0).abs() < 1e-12 && l[0].abs() < 1e-12, "{l:?}");
        let fov = c["fov"].as_float().expect("fov");
        assert!((fov - (2.0 * (18.0f64 * 0.5 / 35.0).atan()).to_degrees()).abs() < 1e-12);
        for (extra, says) in [
            ("eye = [0, 0, 0]\n", "camera.eye and camera.matrix_world"),
            ("fov = 30.0\n", "camera.fov and camera.focal_length"),
        ] {
            let mut t: toml::Table = format!("{text}{extra}").parse().expect("toml");
            assert!(resolve(&mut t).unwrap_err().contains(says));
        }
        let mut t: toml::Table = "[camera]\nsensor_width = 24\n".parse().expect("toml");
        assert!(resolve(&mut t)
            .unwrap_err()
            .contains("only with camera.focal_length"));
        // An f-number is a lens radius: 50 mm at f/2.8 is 50 / 5.6 mm.
        let mut t: toml::Table = format!("{text}aperture_fstop = 2.8\n")
            .parse()
            .expect("toml");
        resolve(&mut t).expect("resolves");
        let r = t["camera"]["aperture_radius"].as_float().expect("radius");
        assert!((r - 0.035 / 5.6).abs() < 1e-15, "{r}");
        for (extra, says) in [
            (
                "aperture_fstop = 2.8\naperture_radius = 0.01\n",
                "both size the lens",
            ),
            (
                "aperture_fstop = 0\n",
                "camera.aperture_fstop must be a positive f-number",
            ),
        ] {
            let mut t: toml::Table = format!("{text}{extra}").parse().expect("toml");
            assert!(resolve(&mut t).unwrap_err().contains(says), "{extra}");
        }
        let mut t: toml::Table = "[camera]\naperture_fstop = 4\n".parse().expect("toml");
        assert!(present(&t));
        assert!(resolve(&mut t)
            .unwrap_err()
            .contains("camera.aperture_fstop is read only with camera.focal_length"));
        let mut t: toml::Table = "[camera]\nmatrix_world = [1, 2]\n".parse().expect("toml");
        assert!(resolve(&mut t)
            .unwrap_err()
            .contains("four rows of four numbers"));
    }

    #[test]
    fn a_blender_shift_is_in_units_of_the_fitted_side() {
        // 400 × 200: the longer side is the width. Under auto and horizontal fits Blender's
        // shift is already in its units; fitted vertically it is in the height's, half.
        for (fit, want) in [("auto", 0.1), ("horizontal", 0.1), ("vertical", 0.05)] {
            let text = format!(
                "[camera]\nfocal_length = 50\nsensor_fit = \"{fit}\"\nshift_x = 0.1\n\
                 shift_y = -0.2\nwidth = 400\nheight = 200\n"
            );
            let mut t: toml::Table = text.parse().expect("toml");
            assert!(present(&t));
            resolve(&mut t).expect("resolves");
            let shift: Vec<f64> = t["camera"]["shift"]
                .as_array()
                .expect("shift")
                .iter()
                .filter_map(number)
                .collect();
            assert!(
                (shift[0] - want).abs() < 1e-12 && (shift[1] + 2.0 * want).abs() < 1e-12,
                "{fit}: {shift:?}"
            );
        }
        let mut t: toml::Table = "[camera]\nshift = [0, 0]\nshift_x = 0.1\n"
            .parse()
            .expect("toml");
        assert!(resolve(&mut t)
            .unwrap_err()
            .contains("camera.shift and camera.shift_x"));
        let mut t: toml::Table = "[camera]\nshift_y = \"up\"\n".parse().expect("toml");
        assert!(resolve(&mut t)
            .unwrap_err()
            .contains("camera.shift_y must be a finite number"));
    }
}
