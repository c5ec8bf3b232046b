//! OpenImageIO through the shim: images from writers independent of it read back exactly,
//! and every bad file gets its kind of error with the file's name.

use std::path::Path;

use oiio_sys::{read, ErrorKind};
use plume_tests::{write_png_rgb8, write_radiance_hdr, Scratch};

/// A lat-long-like test pattern: every pixel different, values above 1, rows unlike
/// columns, so a flip, a transpose or a clamp shows.
fn pattern(x: usize, y: usize) -> [f32; 3] {
    [
        0.1 + 0.07 * x as f32,
        2.5 - 0.09 * y as f32,
        0.02 + 0.01 * (x * y) as f32,
    ]
}

#[test]
fn a_radiance_hdr_reads_back_as_written() {
    let d = Scratch::new("oiio-hdr");
    let path = d.join("sky.hdr");
    let (w, h) = (24, 12);
    let stored = write_radiance_hdr(&path, w, h, pattern);
    let image = read(&path).expect("read the .hdr");
    assert_eq!((image.width, image.height), (w, h));
    assert_eq!(image.channels, ["R", "G", "B"]);
    assert_eq!(image.format, "hdr");
    assert!(image.is_float, "RGBE is a float format");
    assert_eq!(image.colorspace.to_ascii_lowercase(), "linear");
    for (i, (got, want)) in image.pixels.chunks_exact(3).zip(&stored).enumerate() {
        // OpenImageIO decodes as Ward's rgbe.c does, m · 2^(e − 136): exactly the
        // stored values.
        assert_eq!(got, want, "pixel {i}");
        // And the stored values are the pattern to 8 bits.
        let truth = pattern(i % w, i / w);
        let top = truth[0].max(truth[1]).max(truth[2]);
        for c in 0..3 {
            assert!((want[c] - truth[c]).abs() <= top / 128.0, "pixel {i} {c}");
        }
    }
}

#[test]
fn an_8_bit_png_reads_as_its_codes_in_srgb() {
    let d = Scratch::new("oiio-png");
    let path = d.join("plate.png");
    let (w, h) = (7u32, 5u32);
    let code = |x: u32, y: u32, c: u32| ((x * 37 + y * 11 + c * 80) % 256) as u8;
    write_png_rgb8(&path, 7, 5, |x, y| {
        [0, 1, 2].map(|c| code(x as u32, y as u32, c))
    });
    let image = read(&path).expect("read the PNG");
    assert_eq!((image.width, image.height, image.bits), (7, 5, 8));
    assert!(!image.is_float);
    assert_eq!(image.colorspace, "sRGB");
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let got = image.pixels[((y * w + x) * 3 + c) as usize];
                let want = f32::from(code(x, y, c)) / 255.0;
                assert!(
                    (got - want).abs() < 1e-6,
                    "({x}, {y}) {c}: {got} against {want}"
                );
            }
        }
    }
}

fn kind_of(path: &Path) -> (ErrorKind, String) {
    let e = read(path).expect_err("a bad file read");
    let text = e.to_string();
    assert!(text.starts_with(&path.display().to_string()), "{text}");
    (e.kind, text)
}

#[test]
fn bad_files_are_named_with_what_is_wrong() {
    let d = Scratch::new("oiio-bad");
    let good = d.join("good.hdr");
    write_radiance_hdr(&good, 64, 32, pattern);
    let bytes = std::fs::read(&good).expect("read");
    let cases: Vec<(&str, Vec<u8>, ErrorKind)> = vec![
        ("empty.hdr", vec![], ErrorKind::Empty),
        (
            "truncated.hdr",
            bytes[..bytes.len() / 2].to_vec(),
            ErrorKind::Corrupt,
        ),
        ("notes.hdr", b"{\"sky\": 1}\n".to_vec(), ErrorKind::NotImage),
        (
            "notes.txt",
            b"plain text, no image\n".repeat(20),
            ErrorKind::NotImage,
        ),
    ];
    for (name, content, want) in cases {
        let p = d.join(name);
        std::fs::write(&p, content).expect("write");
        let (kind, text) = kind_of(&p);
        assert_eq!(kind, want, "{name}: {text}");
    }
    assert_eq!(kind_of(&d.join("missing.hdr")).0, ErrorKind::NotFound);
    assert_eq!(kind_of(&d).0, ErrorKind::NotFound);
    // The good file still reads after the bad ones (no state left behind), from several
    // threads at once.
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| assert_eq!(read(&good).expect("read").width, 64));
        }
    });
}

#[test]
fn a_deep_exr_reads_back_as_written_and_flattens_front_to_back() {
    use oiio_sys::{read_deep, read_deep_flattened, write_deep, DeepImage};
    let d = Scratch::new("oiio-deep");
    let path = d.join("deep.exr");
    // A 3 × 2 window at (1, 1) of a 5 × 4 frame: pixel 0 with two volume samples, pixel 1
    // with none, the others with one each.
    let channels: Vec<String> = ["R", "G", "B", "A", "Z", "ZBack"]
        .map(String::from)
        .to_vec();
    let counts = vec![2, 0, 1, 1, 1, 1];
    let mut values = vec![
        0.2, 0.1, 0.05, 0.25, 1.0, 2.0, // front sample of pixel 0: colour premultiplied
        0.4, 0.3, 0.2, 0.5, 2.0, 3.0, // its back one
    ];
    for p in 2..6 {
        let a = 0.1 * p as f32;
        values.extend([a, 0.5 * a, 0.25 * a, a, p as f32, p as f32 + 0.5]);
    }
    let image = DeepImage {
        width: 3,
        height: 2,
        origin: [1, 1],
        full: [5, 4],
        channels: channels.clone(),
        half: vec![false; 6],
        counts: counts.clone(),
        values: values.clone(),
    };
    let m: [f32; 16] = std::array::from_fn(|i| i as f32);
    write_deep(
        &path,
        &image,
        &[("software", "plume test")],
        &[("worldToCamera", m)],
    )
    .expect("write the deep EXR");
    let (back, flat) = read_deep_flattened(&path).expect("read it back");
    assert_eq!(
        (back.width, back.height, back.origin, back.full),
        (3, 2, [1, 1], [5, 4])
    );
    assert_eq!(back.counts, counts);
    // OpenImageIO may order the channels as OpenEXR stores them (alphabetically).
    for (s, sample) in values.chunks_exact(6).enumerate() {
        for (c, name) in channels.iter().enumerate() {
            let k = back.channel(name).expect("channel");
            assert_eq!(back.values[s * 6 + k], sample[c], "sample {s} {name}");
        }
    }
    // Pixel 0 flattened: front over back, C = C0 + (1 − A0) C1, A = A0 + (1 − A0) A1.
    let (r, a) = (back.channel("R").unwrap(), back.channel("A").unwrap());
    assert!((flat[r] - (0.2 + 0.75 * 0.4)).abs() < 1e-6, "R {}", flat[r]);
    assert!(
        (flat[a] - (0.25 + 0.75 * 0.5)).abs() < 1e-6,
        "A {}",
        flat[a]
    );
    // An empty pixel flattens to nothing.
    assert_eq!(flat[6 + a], 0.0);
    // OpenEXR's own tool sees a deep scanline file with the attributes.
    let header = std::process::Command::new("exrheader")
        .arg(&path)
        .output()
        .expect("run exrheader");
    let text = String::from_utf8_lossy(&header.stdout);
    assert!(text.contains("deepscanline"), "{text}");
    assert!(
        text.contains("plume test") && text.contains("worldToCamera"),
        "{text}"
    );
    assert!(back.half.iter().all(|&h| !h), "{:?}", back.half);
    // Colour and alpha as half, depths as float: each value comes back rounded to its
    // channel's type, and exrheader names the types.
    let halves = d.join("deep_half.exr");
    let half = channels.iter().map(|c| !c.starts_with('Z')).collect();
    write_deep(&halves, &DeepImage { half, ..image }, &[], &[]).expect("write half");
    let back = read_deep(&halves).expect("read it back");
    for (s, sample) in values.chunks_exact(6).enumerate() {
        for (c, name) in channels.iter().enumerate() {
            let k = back.channel(name).expect("channel");
            let want = match name.starts_with('Z') {
                true => sample[c],
                false => half::f16::from_f32(sample[c]).to_f32(),
            };
            assert_eq!(back.values[s * 6 + k], want, "sample {s} {name}");
            assert_eq!(back.half[k], !name.starts_with('Z'), "{name}");
        }
    }
    let header = std::process::Command::new("exrheader")
        .arg(&halves)
        .output()
        .expect("run exrheader");
    let text = String::from_utf8_lossy(&header.stdout);
    assert!(
        text.contains("R, 16-bit floating-point") && text.contains("ZBack, 32-bit floating-point"),
        "{text}"
    );
    // A flat image is not read as deep.
    let hdr = d.join("flat.hdr");
    write_radiance_hdr(&hdr, 4, 4, pattern);
    assert_eq!(read_deep(&hdr).unwrap_err().kind, ErrorKind::Unsupported);
}
