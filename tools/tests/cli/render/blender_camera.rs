//! A Blender camera (`camera.matrix_world`, `camera.focal_length`) renders through the
//! look-at camera it stands for: the EXR's camera matrices are that camera's, and the shot
//! as rendered has the look-at form. Bad Blender keys are named with their line.

use super::{plume, smoke_shot, tmp};
use glam::DVec3;
use std::path::Path;

/// The EXR's `worldToCamera` and `worldToNDC`.
fn camera_of(exr: &Path) -> ([f32; 16], [f32; 16]) {
    let meta = exr::meta::MetaData::read_from_file(exr, false).expect("meta");
    let a = &meta.headers[0].own_attributes;
    (
        a.world_to_camera.expect("worldToCamera"),
        a.world_to_normalized_device.expect("worldToNDC"),
    )
}

fn render(shot: &Path, out: &Path) -> String {
    let r = plume(&[
        "render",
        shot.to_str().expect("utf-8"),
        "--spp",
        "1",
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn a_blender_camera_renders_through_the_look_at_camera_it_stands_for() {
    let dir = tmp("blender-camera");
    let look_at = smoke_shot(&dir, "");
    let body = std::fs::read_to_string(&look_at).expect("read");
    let a = dir.join("look_at.exr");
    render(&look_at, &a);

    // The smoke shot's camera (eye, look_at, z up, 32° on a square frame) as Blender holds
    // it: the world matrix of a camera that looks down its −Z with +Y up, and the focal
    // length that shows 32° across a 36 mm sensor.
    let (eye, target) = (DVec3::new(1.48, -3.2, 1.6), DVec3::new(1.48, 1.48, 1.35));
    let f = (target - eye).normalize();
    let r = f.cross(DVec3::Z).normalize();
    let u = r.cross(f);
    let cols = [r, u, -f, eye];
    let rows: Vec<String> = (0..3)
        .map(|i| {
            format!(
                "[{}, {}, {}, {}]",
                cols[0][i], cols[1][i], cols[2][i], cols[3][i]
            )
        })
        .chain(["[0, 0, 0, 1]".to_string()])
        .collect();
    let focal = 18.0 / 16f64.to_radians().tan();
    let blender = body.replace(
        "eye = [1.48, -3.2, 1.6]\nlook_at = [1.48, 1.48, 1.35]\nfov = 32.0",
        &format!(
            "matrix_world = [{}]\nfocal_length = {focal}",
            rows.join(", ")
        ),
    );
    assert!(blender.contains("matrix_world") && !blender.contains("fov"));
    let shot = dir.join("blender.toml");
    std::fs::write(&shot, &blender).expect("write");
    let b = dir.join("blender.exr");
    render(&shot, &b);
    let ((ca, na), (cb, nb)) = (camera_of(&a), camera_of(&b));
    for (x, y) in ca.iter().chain(&na).zip(cb.iter().chain(&nb)) {
        assert!((x - y).abs() < 1e-5, "{ca:?} {na:?}\nvs\n{cb:?} {nb:?}");
    }
    // The shot as rendered is the look-at camera.
    let r = plume(&["info", "--shot", b.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.contains("eye = [1.48, -3.2, 1.6]")
            && text.contains("fov = ")
            && !text.contains("matrix_world"),
        "{text}"
    );

    // Bad Blender keys are refused with their line.
    for (from, to, says) in [
        (
            "focal_length = ",
            "fov = 30.0\nfocal_length = ",
            "camera.fov and camera.focal_length",
        ),
        (
            "[0, 0, 0, 1]",
            "[0, 0, 1, 1]",
            "line 9, column 1: camera.matrix_world must be a camera's",
        ),
        (
            "focal_length = ",
            "sensor_fit = \"diagonal\"\nfocal_length = ",
            "camera.sensor_fit must be",
        ),
    ] {
        std::fs::write(&shot, blender.replace(from, to)).expect("write");
        let r = plume(&[
            "render",
            shot.to_str().expect("utf-8"),
            "-o",
            b.to_str().expect("utf-8"),
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            !r.status.success() && err.contains("blender.toml") && err.contains(says),
            "{says}: {err}"
        );
    }
}
