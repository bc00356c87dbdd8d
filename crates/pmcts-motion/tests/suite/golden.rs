//! The Dubins solver against Walker's C library on `golden/dubins_shortest.csv`.

use std::f64::consts::TAU;

use pmcts_motion::{Pose2, Word, dubins};

/// One row of the golden file.
#[derive(Debug)]
struct Query {
    from: Pose2,
    to: Pose2,
    radius: f64,
    word: Word,
    length: f64,
    segments: [f64; 3],
    middle: Pose2,
}

fn read_golden(dir: &std::path::Path) -> Vec<Query> {
    let path = dir.join("dubins_shortest.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|error| panic!("{}: {error}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header line").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let names = [
        "x0",
        "y0",
        "theta0",
        "x1",
        "y1",
        "theta1",
        "rho",
        "length",
        "seg0",
        "seg1",
        "seg2",
        "mid_x",
        "mid_y",
        "mid_theta",
    ];
    let indices: Vec<usize> = names.iter().map(|name| column(name)).collect();
    let word_index = column("word");
    lines
        .filter(|line| !line.trim().is_empty())
        .map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            let v: Vec<f64> = indices
                .iter()
                .map(|&i| fields[i].parse().expect("number"))
                .collect();
            Query {
                from: Pose2::new(v[0], v[1], v[2]),
                to: Pose2::new(v[3], v[4], v[5]),
                radius: v[6],
                word: fields[word_index].parse().expect("word"),
                length: v[7],
                segments: [v[8], v[9], v[10]],
                middle: Pose2::new(v[11], v[12], v[13]),
            }
        })
        .collect()
}

fn angle_gap(a: f64, b: f64) -> f64 {
    let gap = (a - b).rem_euclid(TAU);
    gap.min(TAU - gap)
}

#[test]
fn shortest_matches_walker_library() {
    let Some(dir) = pmcts_test_support::shared_golden() else {
        return;
    };
    let queries = read_golden(&dir);
    assert_eq!(queries.len(), 400);
    let mut n_ccc = 0;
    for (row, query) in queries.iter().enumerate() {
        let path = dubins::shortest(query.from, query.to, query.radius).expect("a path exists");
        assert!(
            (path.length() - query.length).abs() <= 1e-9,
            "row {row}: length {} vs {} ({} vs {})",
            path.length(),
            query.length,
            path.word(),
            query.word
        );
        // Where another word ties, compare with the golden word's own path.
        let reference = if path.word() == query.word {
            path
        } else {
            let golden_word = dubins::path(query.from, query.to, query.radius, query.word)
                .expect("golden word exists");
            assert!(
                (golden_word.length() - path.length()).abs() <= 1e-9,
                "row {row}: word {} chosen, golden {} is not a tie",
                path.word(),
                query.word
            );
            golden_word
        };
        for (ours, theirs) in reference.segment_lengths().iter().zip(&query.segments) {
            assert!(
                (ours - theirs).abs() <= 1e-9,
                "row {row}: segments {:?} vs {:?}",
                reference.segment_lengths(),
                query.segments
            );
        }
        let middle = reference.sample(reference.length() / 2.0);
        assert!(
            (middle.x - query.middle.x).abs() <= 1e-9
                && (middle.y - query.middle.y).abs() <= 1e-9
                && angle_gap(middle.theta, query.middle.theta) <= 1e-9,
            "row {row}: middle {middle:?} vs {:?}",
            query.middle
        );
        assert!((0.0..TAU).contains(&middle.theta));
        if matches!(query.word, Word::RLR | Word::LRL) {
            n_ccc += 1;
        }
    }
    // The file exercises the CCC words too.
    assert!(n_ccc >= 20, "only {n_ccc} CCC queries");
}
