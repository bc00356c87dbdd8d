//! Controls of a world's difficulty: the background of a synthetic world, and grid-crops worlds
//! that draw one crop of a real grid per world seed.

use crate::common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use pmcts_env::{Extent, Field, GaussianSourcesConfig, LoadOptions};
use pmcts_sim::config::{FieldConfig, WorldConfig};
use pmcts_sim::{SimError, World};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

fn world(text: &str) -> WorldConfig {
    toml::from_str(text).unwrap_or_else(|error| panic!("{error}\n{text}"))
}

fn synthetic(background: &str) -> WorldConfig {
    world(&format!("[field]\nkind = \"synthetic\"\n{background}\n"))
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|value| value.to_bits()).collect()
}

/// The key of an `InvalidConfig` error, or a panic naming what came instead.
fn invalid_key(error: SimError) -> String {
    match error {
        SimError::InvalidConfig { key, .. } => key,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Background
// ---------------------------------------------------------------------------------------------

#[test]
fn a_default_background_leaves_the_world_bit_for_bit_unchanged() {
    let without = synthetic("");
    let spelled_out = [
        "background = {}",
        "background = { offset = 0.0, trend = 0.0, bump = 0.0 }",
        "background = { bump_spread = [100.0, 200.0] }",
    ];
    for seed in [0, 1, 7, 2019] {
        let reference = World::build(&without.validate().unwrap(), seed).unwrap();
        assert!(reference.background().is_none());
        // The world as it was built before backgrounds existed: the sources drawn from stream
        // 0 of the seed, evaluated at the estimation grid's cell centres.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0);
        let sources = GaussianSourcesConfig::default().sample(&mut rng).unwrap();
        let grid = reference.grid();
        let mut expected = vec![0.0; grid.len()];
        sources.values(&grid.centres(), &mut expected);
        assert_eq!(
            bits(reference.ground_truth()),
            bits(&expected),
            "seed {seed}"
        );
        assert_eq!(reference.sources().unwrap(), sources.sources());

        for text in spelled_out {
            let other = World::build(&synthetic(text).validate().unwrap(), seed).unwrap();
            assert!(other.background().is_none(), "{text}");
            assert_eq!(
                bits(other.ground_truth()),
                bits(reference.ground_truth()),
                "{text}, seed {seed}"
            );
            assert_eq!(other.field_description(), reference.field_description());
        }
    }
    // The default background is left out of the serialized configuration, so that the
    // configurations (and their hashes) of existing experiments keep their form.
    let json = serde_json::to_string(&WorldConfig::default()).unwrap();
    assert!(!json.contains("background"), "{json}");
    let json = serde_json::to_string(&synthetic("background = { trend = 0.3 }")).unwrap();
    assert!(json.contains("background"), "{json}");
}

/// The background's formula, written out from its documented definition.
fn expected_background(background: &pmcts_env::SmoothBackground, x: f64, y: f64) -> f64 {
    let (width, height) = (10_000.0, 10_000.0);
    let (ux, uy) = (background.direction().cos(), background.direction().sin());
    let length = width * ux.abs() + height * uy.abs();
    let along = (x - width / 2.0) * ux + (y - height / 2.0) * uy;
    let bump = background.bump();
    let squared = (x - bump.centre_x).powi(2) + (y - bump.centre_y).powi(2);
    background.offset()
        + background.trend() * (along / length + 0.5)
        + bump.amplitude * (-squared / (2.0 * bump.spread * bump.spread)).exp()
}

#[test]
fn the_background_adds_exactly_the_background_function() {
    let flat = synthetic("");
    let text = "background = { offset = 0.2, trend = 0.3, bump = 0.15, bump_spread = [2500.0, \
                4000.0] }";
    let with = synthetic(text);
    for seed in [0, 3, 11] {
        let (plain, shifted) = (
            World::build(&flat.validate().unwrap(), seed).unwrap(),
            World::build(&with.validate().unwrap(), seed).unwrap(),
        );
        // The same sources: the background has a random stream of its own.
        assert_eq!(plain.sources().unwrap(), shifted.sources().unwrap());
        let background = shifted.background().expect("a background");
        assert_eq!(
            (
                background.offset(),
                background.trend(),
                background.bump().amplitude
            ),
            (0.2, 0.3, 0.15)
        );
        assert!((0.0..std::f64::consts::TAU).contains(&background.direction()));
        assert!((2_500.0..=4_000.0).contains(&background.bump().spread));
        let bump = background.bump();
        assert!((0.0..=10_000.0).contains(&bump.centre_x));
        assert!((0.0..=10_000.0).contains(&bump.centre_y));

        let grid = shifted.grid();
        for cell in 0..grid.len() {
            let (x, y) = grid.centre(cell);
            let difference = shifted.ground_truth()[cell] - plain.ground_truth()[cell];
            let expected = expected_background(background, x, y);
            assert!(
                (difference - expected).abs() < 1e-12,
                "seed {seed}, cell {cell}: {difference} vs {expected}"
            );
        }
        // The robot measures the same field: sources plus background, at any point.
        for (x, y) in [(0.0, 0.0), (1_234.5, 9_876.5), (10_000.0, 5_000.0)] {
            let sum = plain.field().value(x, y) + expected_background(background, x, y);
            assert!((shifted.field().value(x, y) - sum).abs() < 1e-12);
        }
        assert!(shifted.field().value(-1.0, 0.0).is_nan());
        assert!(
            shifted
                .field_description()
                .contains("background: offset 0.2"),
            "{}",
            shifted.field_description()
        );
    }
}

#[test]
fn the_trend_spans_zero_to_its_amplitude_over_the_world() {
    let world = World::build(
        &synthetic("background = { trend = 0.4 }")
            .validate()
            .unwrap(),
        5,
    )
    .unwrap();
    let background = world.background().unwrap();
    let corners = [
        (0.0, 0.0),
        (10_000.0, 0.0),
        (0.0, 10_000.0),
        (10_000.0, 10_000.0),
    ];
    let values: Vec<f64> = corners
        .iter()
        .map(|&(x, y)| background.value(x, y))
        .collect();
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        low.abs() < 1e-12 && (high - 0.4).abs() < 1e-12,
        "{values:?}"
    );
}

#[test]
fn the_background_follows_the_seed() {
    let config = synthetic("background = { offset = -0.1, trend = 0.3, bump = 0.2 }");
    let draw = |seed| {
        *World::build(&config.validate().unwrap(), seed)
            .unwrap()
            .background()
            .unwrap()
    };
    assert_eq!(draw(4), draw(4));
    let drawn: Vec<_> = (0..6).map(draw).collect();
    for (index, first) in drawn.iter().enumerate() {
        for second in &drawn[index + 1..] {
            assert_ne!(first.direction(), second.direction());
            assert_ne!(first.bump().centre_x, second.bump().centre_x);
        }
    }
    // The placement does not depend on the amplitudes: only the amplitudes change.
    let other = synthetic("background = { offset = 0.5, trend = 0.1, bump = 0.05 }");
    let moved = *World::build(&other.validate().unwrap(), 4)
        .unwrap()
        .background()
        .unwrap();
    assert_eq!(moved.direction(), draw(4).direction());
    assert_eq!(
        (moved.bump().centre_x, moved.bump().spread),
        (draw(4).bump().centre_x, draw(4).bump().spread)
    );
}

#[test]
fn background_errors_name_their_keys() {
    let cases = [
        ("offset = nan", "world.field.background.offset"),
        ("offset = inf", "world.field.background.offset"),
        ("trend = -0.1", "world.field.background.trend"),
        ("trend = inf", "world.field.background.trend"),
        ("bump = -1.0", "world.field.background.bump"),
        ("bump = nan", "world.field.background.bump"),
        (
            "bump_spread = [0.0, 10.0]",
            "world.field.background.bump_spread",
        ),
        (
            "bump_spread = [50.0, 10.0]",
            "world.field.background.bump_spread",
        ),
        (
            "bump_spread = [1.0, inf]",
            "world.field.background.bump_spread",
        ),
    ];
    for (entry, key) in cases {
        let config = synthetic(&format!("background = {{ {entry} }}"));
        assert_eq!(invalid_key(config.validate().unwrap_err()), key, "{entry}");
        assert_eq!(
            invalid_key(
                config
                    .validate()
                    .and_then(|config| World::build(&config, 0))
                    .unwrap_err()
            ),
            key,
            "{entry}"
        );
    }
    let error = toml::from_str::<WorldConfig>(
        "[field]\nkind = \"synthetic\"\nbackground = { slope = 1.0 }\n",
    )
    .unwrap_err();
    assert!(
        error.to_string().contains("unknown field `slope`"),
        "{error}"
    );
}

// ---------------------------------------------------------------------------------------------
// Grid crops: configuration
// ---------------------------------------------------------------------------------------------

const ONE_SOURCE: &str = "[[field.sources]]\npath = \"grid.npy\"\n";

fn crops(field: &str, sources: &str) -> WorldConfig {
    world(&format!(
        "[field]\nkind = \"grid_crops\"\n{field}\n{sources}"
    ))
}

#[test]
fn grid_crops_errors_name_their_keys() {
    let cases = [
        (
            crops("crop = { rows = 4, cols = 4 }\nsources = []", ""),
            "world.field.sources",
        ),
        (
            crops("crop = { rows = 1, cols = 4 }", ONE_SOURCE),
            "world.field.crop.rows",
        ),
        (
            crops("crop = { rows = 4, cols = 0 }", ONE_SOURCE),
            "world.field.crop.cols",
        ),
        (crops("", ONE_SOURCE), "world.field.crop"),
        (
            crops(
                "",
                "[[field.sources]]\npath = \"a.npy\"\ncrop = { rows = 4, cols = 1 }\n",
            ),
            "world.field.sources[0].crop.cols",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nland = [-0.1, 0.5]",
                ONE_SOURCE,
            ),
            "world.field.land",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nland = [0.6, 0.5]",
                ONE_SOURCE,
            ),
            "world.field.land",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nland = [0.0, 1.5]",
                ONE_SOURCE,
            ),
            "world.field.land",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nland = [0.0, nan]",
                ONE_SOURCE,
            ),
            "world.field.land",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }",
                "[[field.sources]]\npath = \"a.npy\"\n[[field.sources]]\npath = \"\"\n",
            ),
            "world.field.sources[1].path",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }",
                "[[field.sources]]\npath = \"a.nc\"\ntimes = 0\n",
            ),
            "world.field.sources[0].times",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }",
                "[[field.sources]]\npath = \"a.nc\"\ntimes = 5\nselect = { time = 1 }\n",
            ),
            "world.field.sources[0].times",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nwater_disc = { x = 3000.0, y = 3500.0, radius \
                 = -1.0 }",
                ONE_SOURCE,
            ),
            "world.field.water_disc.radius",
        ),
        (
            crops(
                "crop = { rows = 4, cols = 4 }\nwater_disc = { x = 30000.0, y = 3500.0, \
                 radius = 1.0 }",
                ONE_SOURCE,
            ),
            "world.field.water_disc.x",
        ),
    ];
    for (config, key) in cases {
        let error = config.validate().unwrap_err();
        assert_eq!(invalid_key(error), key, "{config:?}");
        // Nothing runs: the world is not built (no file is read).
        assert_eq!(
            invalid_key(
                config
                    .validate()
                    .and_then(|config| World::build(&config, 0))
                    .unwrap_err()
            ),
            key
        );
    }
    let error = toml::from_str::<WorldConfig>(
        "[field]\nkind = \"grid_crops\"\ncrop = { rows = 4, cols = 4 }\n[[field.sources]]\n\
         path = \"a.npy\"\nlayer = 2\n",
    )
    .unwrap_err();
    assert!(
        error.to_string().contains("unknown field `layer`"),
        "{error}"
    );
}

#[test]
fn data_paths_resolve_against_a_base() {
    let mut config = crops(
        "crop = { rows = 4, cols = 4 }",
        "[[field.sources]]\npath = \"data/a.npy\"\n[[field.sources]]\npath = \"/abs/b.nc\"\n",
    );
    config.field.resolve_paths(Path::new("/project"));
    assert_eq!(
        config.field.data_paths(),
        [Path::new("/project/data/a.npy"), Path::new("/abs/b.nc")]
    );
    let mut grid = world("[field]\nkind = \"grid\"\npath = \"c.csv\"\n");
    grid.field.resolve_paths(Path::new("/project"));
    assert_eq!(grid.field.data_paths(), [Path::new("/project/c.csv")]);
    assert!(WorldConfig::default().field.data_paths().is_empty());
}

// ---------------------------------------------------------------------------------------------
// Grid crops: worlds from the shared data
// ---------------------------------------------------------------------------------------------

/// A drawn crop, read back from [`World::field_description`].
#[derive(Debug, PartialEq)]
struct Drawn {
    file: String,
    time: Option<usize>,
    rows: (usize, usize),
    cols: (usize, usize),
}

fn parse_description(text: &str) -> Drawn {
    let range = |part: &str| {
        let (start, end) = part.split_once("..").unwrap();
        (start.parse().unwrap(), end.parse().unwrap())
    };
    let (name, ranges) = text.split_once(" rows ").unwrap();
    let (rows, cols) = ranges.split_once(", cols ").unwrap();
    let (file, time) = match name.split_once("[time=") {
        Some((file, time)) => (file, Some(time.trim_end_matches(']').parse().unwrap())),
        None => (name, None),
    };
    Drawn {
        file: file.to_owned(),
        time,
        rows: range(rows),
        cols: range(cols),
    }
}

/// Crops of the three SRTM tiles; `extra` goes into `[field]`, `prefix` before each file name.
fn srtm_crops_with(data: &Path, size: usize, extra: &str, prefix: &str) -> WorldConfig {
    let sources: String = ["N17E073.npy", "N43W080.npy", "N45W123.npy"]
        .iter()
        .map(|file| {
            format!(
                "[[field.sources]]\npath = {:?}\n",
                data.join(format!("{prefix}{file}"))
            )
        })
        .collect();
    crops(
        &format!("crop = {{ rows = {size}, cols = {size} }}\n{extra}"),
        &sources,
    )
}

fn srtm_crops(data: &Path, size: usize) -> WorldConfig {
    srtm_crops_with(data, size, "", "srtm_")
}

fn ocean_crops(data: &Path, land: [f64; 2], water_disc: &str) -> WorldConfig {
    crops(
        &format!("land = [{}, {}]\n{water_disc}", land[0], land[1]),
        &format!(
            "[[field.sources]]\npath = {:?}\narray = \"tos\"\ncrop = {{ rows = 30, cols = 30 }}\n\
             [[field.sources]]\npath = {:?}\narray = \"surface_temperature\"\ntimes = 54\n\
             crop = {{ rows = 18, cols = 18 }}\n",
            data.join("nemo_sst_2015_01.nc"),
            data.join("ostia_sst_monthly.nc"),
        ),
    )
}

/// The `kind = "grid"` world of the drawn crop, with the rest of `config`.
fn explicit_crop(config: &WorldConfig, data: &Path, drawn: &Drawn) -> WorldConfig {
    let array = match drawn.file.as_str() {
        "nemo_sst_2015_01.nc" => "array = \"tos\"\n",
        "ostia_sst_monthly.nc" => "array = \"surface_temperature\"\n",
        _ => "",
    };
    let select = drawn
        .time
        .map(|time| format!("select = {{ time = {time} }}\n"))
        .unwrap_or_default();
    let field: FieldConfig = toml::from_str(&format!(
        "kind = \"grid\"\npath = {:?}\n{array}{select}crop = {{ row = {}, col = {}, rows = {}, \
         cols = {} }}\nnormalise = true\n",
        data.join(&drawn.file),
        drawn.rows.0,
        drawn.cols.0,
        drawn.rows.1 - drawn.rows.0,
        drawn.cols.1 - drawn.cols.0
    ))
    .unwrap();
    WorldConfig {
        field,
        ..config.clone()
    }
}

#[test]
fn grid_crops_follow_the_seed() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let config = srtm_crops(&data, 90);
    let first = World::build(&config.validate().unwrap(), 0).unwrap();
    let again = World::build(&config.validate().unwrap(), 0).unwrap();
    assert_eq!(first.field_description(), again.field_description());
    assert_eq!(bits(first.ground_truth()), bits(again.ground_truth()));
    let second = World::build(&config.validate().unwrap(), 1).unwrap();
    assert_ne!(first.field_description(), second.field_description());
    assert_ne!(bits(first.ground_truth()), bits(second.ground_truth()));

    let mut files = BTreeSet::new();
    let mut positions = BTreeSet::new();
    for seed in 0..24 {
        let world = World::build(&config.validate().unwrap(), seed).unwrap();
        let drawn = parse_description(world.field_description());
        assert_eq!(
            (drawn.rows.1 - drawn.rows.0, drawn.cols.1 - drawn.cols.0),
            (90, 90)
        );
        assert!(drawn.rows.1 <= 360 && drawn.cols.1 <= 360, "{drawn:?}");
        // The estimation grid is "native": the crop's own cells.
        assert_eq!((world.grid().rows, world.grid().cols), (90, 90));
        files.insert(drawn.file);
        positions.insert((drawn.rows.0, drawn.cols.0));
    }
    assert_eq!(files.len(), 3, "every tile is drawn in 24 seeds: {files:?}");
    assert!(positions.len() > 20, "{positions:?}");
}

#[test]
fn a_crop_is_the_grid_world_of_the_same_explicit_crop() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let mut srtm = srtm_crops(&data, 90);
    // As in experiments/real-worlds.toml: 90 x 90 cells in blocks of 3 x 3.
    srtm.estimation_grid = pmcts_sim::config::EstimationGrid::Cells { rows: 30, cols: 30 };
    let ocean = ocean_crops(&data, [0.2, 0.5], "");
    for (config, seeds) in [(&srtm, 0..4), (&ocean, 0..6)] {
        for seed in seeds {
            let world = World::build(&config.validate().unwrap(), seed).unwrap();
            let drawn = parse_description(world.field_description());
            let grid =
                World::build(&explicit_crop(config, &data, &drawn).validate().unwrap(), 0).unwrap();
            assert_eq!(world.grid(), grid.grid());
            assert_eq!(
                bits(world.ground_truth()),
                bits(grid.ground_truth()),
                "{}",
                world.field_description()
            );
            assert_eq!(world.field_description(), grid.field_description());
            assert_eq!(world.has_mask(), grid.has_mask());
        }
    }
}

#[test]
fn a_crops_land_fraction_lies_in_the_range() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let land = [0.2, 0.5];
    let config = ocean_crops(&data, land, "");
    let mut times = BTreeSet::new();
    for seed in 0..16 {
        let world = World::build(&config.validate().unwrap(), seed).unwrap();
        let drawn = parse_description(world.field_description());
        // Recount the land from the stored grid.
        let mut options = LoadOptions::new();
        options.array = Some(
            if drawn.file.starts_with("nemo") {
                "tos"
            } else {
                "surface_temperature"
            }
            .to_owned(),
        );
        if let Some(time) = drawn.time {
            options.select.insert("time".to_owned(), time);
            times.insert(time);
        }
        let stored = pmcts_env::load_grid_with(&data.join(&drawn.file), &options).unwrap();
        let cells = (drawn.rows.1 - drawn.rows.0) * (drawn.cols.1 - drawn.cols.0);
        let masked = (drawn.rows.0..drawn.rows.1)
            .flat_map(|row| (drawn.cols.0..drawn.cols.1).map(move |col| (row, col)))
            .filter(|&(row, col)| stored.get(row, col).is_none())
            .count();
        let fraction = masked as f64 / cells as f64;
        assert!(
            (land[0]..=land[1]).contains(&fraction),
            "{}: {fraction}",
            world.field_description()
        );
        // On the native estimation grid, the truth's NaN cells are that land.
        let nan = world.ground_truth().iter().filter(|v| v.is_nan()).count();
        assert_eq!(nan, masked, "{}", world.field_description());
    }
    assert!(times.len() > 1, "the month is drawn too: {times:?}");
}

#[test]
fn a_water_disc_keeps_the_start_on_water() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let disc = "water_disc = { x = 3000.0, y = 3500.0, radius = 800.0 }";
    let config = ocean_crops(&data, [0.2, 0.5], disc);
    let without = ocean_crops(&data, [0.2, 0.5], "");
    let mut moved = 0;
    for seed in 0..12 {
        let world = World::build(&config.validate().unwrap(), seed).unwrap();
        for step in 0..64 {
            let angle = step as f64 * std::f64::consts::TAU / 64.0;
            for radius in [0.0, 400.0, 800.0] {
                let (x, y) = (3000.0 + radius * angle.cos(), 3500.0 + radius * angle.sin());
                assert!(world.is_observable(x, y), "{}", world.field_description());
            }
        }
        let plain = World::build(&without.validate().unwrap(), seed).unwrap();
        moved += usize::from(plain.field_description() != world.field_description());
    }
    assert!(moved > 0, "the disc rejects some crops");
}

#[test]
fn grid_crops_errors_at_build_name_their_keys() {
    let Some(data) = common::shared_data() else {
        return;
    };
    // A crop larger than the stored grid (OSTIA has 18 rows).
    let ostia = |crop: &str, own: &str| {
        crops(
            crop,
            &format!(
                "[[field.sources]]\npath = {:?}\narray = \"surface_temperature\"\ntimes = 54\n{own}",
                data.join("ostia_sst_monthly.nc")
            ),
        )
    };
    let error = World::build(
        &ostia("crop = { rows = 30, cols = 30 }", "")
            .validate()
            .unwrap(),
        0,
    )
    .unwrap_err();
    let SimError::InvalidConfig { key, reason } = error else {
        panic!("expected InvalidConfig, got {error:?}");
    };
    assert_eq!(key, "world.field.crop");
    assert!(reason.contains("18 x 432"), "{reason}");
    let error = World::build(
        &ostia("", "crop = { rows = 19, cols = 18 }\n")
            .validate()
            .unwrap(),
        0,
    )
    .unwrap_err();
    assert_eq!(invalid_key(error), "world.field.sources[0].crop");

    // No SRTM crop is masked, so none has half its cells masked.
    let config = srtm_crops_with(&data, 20, "land = [0.5, 1.0]", "srtm_");
    let error = World::build(&config.validate().unwrap(), 3).unwrap_err();
    let SimError::InvalidConfig { key, reason } = error else {
        panic!("expected InvalidConfig, got {error:?}");
    };
    assert_eq!(key, "world.field.land");
    assert!(reason.contains("srtm_N"), "{reason}");

    // A missing file is a load error naming it.
    let config = srtm_crops_with(&data, 20, "", "missing_");
    let error = World::build(&config.validate().unwrap(), 0).unwrap_err();
    assert!(
        matches!(&error, SimError::LoadGrid { path, .. } if path.to_string_lossy().contains("missing_N")),
        "{error:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// The experiment files
// ---------------------------------------------------------------------------------------------

/// The `[world]` of an experiment file, its paths resolved against the project root.
fn experiment_world(name: &str) -> WorldConfig {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let text = std::fs::read_to_string(root.join("experiments").join(name)).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let mut config: WorldConfig = table["world"].clone().try_into().unwrap();
    config.field.resolve_paths(&root);
    config
}

#[test]
fn the_experiment_worlds_build_for_every_seed() {
    let Some(_data) = common::shared_data() else {
        return;
    };
    for (name, start) in [
        ("real-worlds.toml", (1_000.0, 1_000.0)),
        ("ocean-worlds.toml", (3_000.0, 3_500.0)),
    ] {
        let config = experiment_world(name);
        assert!(matches!(config.field, FieldConfig::GridCrops(_)), "{name}");
        let mut descriptions = BTreeSet::new();
        for seed in 0..20 {
            let world = World::build(&config.validate().unwrap(), seed).unwrap();
            assert_eq!(
                (world.planning_grid().rows, world.planning_grid().cols),
                (30, 30)
            );
            assert!(world.is_observable(start.0, start.1), "{name}: {seed}");
            assert_eq!(world.field().extent(), Extent::PAPER);
            descriptions.insert(world.field_description().to_owned());
        }
        assert!(descriptions.len() >= 18, "{name}: {descriptions:?}");
    }
}
