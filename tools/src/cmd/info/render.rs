//! `plume info RENDER.exr`: what a render plume wrote holds — its frame and window, its
//! samples, its seed, its channels and the shot it was rendered with
//! ([`plume_cli::rendered::Render`]).

use serde::Serialize;

use plume_cli::rendered::{Render, SampleCounts};

/// One render as `--json` prints it.
#[derive(Serialize)]
pub(super) struct RenderJson {
    path: String,
    bytes: u64,
    /// The full frame (the display window).
    width: u32,
    height: u32,
    /// The data window `[x0, y0, x1, y1)`, from the top left.
    window: [u32; 4],
    spp_min: u32,
    spp_max: u32,
    /// Pixels without samples: an interrupted render's, which `plume render
    /// --skip-rendered` finishes.
    pixels_without_samples: usize,
    /// `render.seed`; null when the shot has none.
    seed: Option<u64>,
    /// The channels in the file's order, and which of them are half floats.
    channels: Vec<String>,
    half: Vec<String>,
    /// The `plume/shot` text as the file holds it: a shot file.
    shot: String,
}

/// `r` as `--json` prints it, with what its samples channel says (`spp`).
pub(super) fn to_json(r: &Render, spp: Option<SampleCounts>) -> RenderJson {
    let (spp_min, spp_max, without) = spp.map_or((0, 0, 0), |s| (s.fewest, s.most, s.without));
    RenderJson {
        path: r.path.display().to_string(),
        bytes: r.bytes,
        width: r.full[0],
        height: r.full[1],
        window: r.window(),
        spp_min,
        spp_max,
        pixels_without_samples: without,
        seed: r.seed().and_then(toml::Value::as_integer).map(|s| s as u64),
        channels: r.channels.iter().map(|c| c.name.clone()).collect(),
        half: r
            .channels
            .iter()
            .filter(|c| c.half)
            .map(|c| c.name.clone())
            .collect(),
        shot: r.shot_text.clone(),
    }
}

/// The render's lines: what it is, its pixels' samples (`spp`: the fewest and most, and
/// those without any), and with `metadata` the shot it was rendered with.
pub(super) fn print(r: &Render, spp: Option<SampleCounts>, metadata: bool) {
    let [w, h] = r.full;
    let [x0, y0, x1, y1] = r.window();
    let window = if [x0, y0, x1, y1] == [0, 0, w, h] {
        String::new()
    } else {
        format!(", pixels [{x0}, {y0}, {x1}, {y1}) of it")
    };
    let without = spp.map_or(0, |s| s.without);
    let spp = match spp {
        Some(s) if s.fewest == s.most => format!("{} spp", s.fewest),
        Some(s) => format!("{}–{} spp", s.fewest, s.most),
        None => "no samples".into(),
    };
    let seed = r.seed().map_or("none".into(), |s| s.to_string());
    let merged = r
        .shot_text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix(plume_cli::rendered::MERGE_HEADER))
        .map_or(String::new(), |n| {
            format!(", a merge of {}", n.trim_end_matches(':'))
        });
    println!(
        "{}  (a plume render{merged}, {} bytes)",
        r.path.display(),
        super::thousands(r.bytes)
    );
    let string = |key| {
        plume_cli::rendered::value_at(&r.shot, key)
            .and_then(toml::Value::as_str)
            .unwrap_or("?")
            .to_string()
    };
    println!(
        "  {w}x{h}{window} at {spp}, seed {seed}, {} tracking, from {}",
        string("render.tracking"),
        string("volume.file")
    );
    match r.cut_short() {
        Some(plume_cli::rendered::CHECKPOINT) => println!(
            "  a checkpoint of a progressive render: it holds the passes rendered by then \
             (plume render --skip-rendered renders it again)"
        ),
        Some(signal) => println!(
            "  cut short by {signal}: a progressive render, it holds the passes before it \
             (plume render --skip-rendered renders it again)"
        ),
        None => {}
    }
    if without > 0 {
        let pixels = u64::from(x1 - x0) * u64::from(y1 - y0);
        println!(
            "  {without} of {pixels} pixels have no samples: {}",
            if merged.is_empty() {
                format!(
                    "it was cut short, by an interrupt or as a checkpoint (plume render {} \
                     -o {0} --skip-rendered renders only those, in place)",
                    r.path.display()
                )
            } else {
                "none of its inputs rendered them".to_string()
            }
        );
    }
    let half: Vec<&str> = r
        .channels
        .iter()
        .filter(|c| c.half)
        .map(|c| c.name.as_str())
        .collect();
    println!(
        "  channels {}{}",
        in_plume_order(
            r.channels.iter().map(|c| c.name.as_str()),
            &light_groups_of(&r.shot),
        )
        .join(" "),
        if half.is_empty() {
            String::new()
        } else {
            format!(" (half floats: {})", half.join(" "))
        }
    );
    if metadata {
        println!("  the shot it was rendered with (plume info --shot prints it alone):");
        for line in r.shot_text.lines() {
            println!("    {line}");
        }
    } else {
        let seeds = r.seeds();
        let again = match seeds.len() {
            // A merge of seeds: its shot is its first input's.
            2.. => format!(
                "renders the first seed's part again, seed {} at {} spp, not the merge of {} \
                 seeds",
                seeds[0],
                plume_cli::rendered::value_at(&r.shot, "render.spp")
                    .map_or("?".into(), ToString::to_string),
                seeds.len()
            ),
            _ => "renders it again".into(),
        };
        println!(
            "  its shot: plume info --shot {} (plume render {0} -o OUT.exr {again})",
            r.path.display()
        );
    }
}

/// Channel names in the order plume writes them (R G B A, the colour AOVs: the emission,
/// then the light groups in the order of `groups`, then the statistics), rather than the
/// file's alphabetical one; names plume does not write last.
fn in_plume_order<'n>(names: impl Iterator<Item = &'n str>, groups: &[String]) -> Vec<&'n str> {
    let colours = std::iter::once("emission").chain(groups.iter().map(String::as_str));
    let order: Vec<String> = ["R", "G", "B", "A"]
        .map(String::from)
        .into_iter()
        .chain(colours.flat_map(|p| ["R", "G", "B"].map(|c| format!("{p}.{c}"))))
        .chain(["samples", "variance", "lookups"].map(String::from))
        .collect();
    let mut names: Vec<&str> = names.collect();
    names.sort_by_key(|n| order.iter().position(|o| o == n).unwrap_or(order.len()));
    names
}

/// The light groups of the shot a render carries, in the order of their AOVs (by kind
/// when the shot does not read as one).
fn light_groups_of(shot: &toml::Table) -> Vec<String> {
    shot.clone()
        .try_into::<plume_cli::shot::Shot>()
        .map(|s| s.light_groups().names)
        .unwrap_or_else(|_| {
            integrator::light_groups::LightGroups::by_kind(0)
                .names()
                .to_vec()
        })
}
