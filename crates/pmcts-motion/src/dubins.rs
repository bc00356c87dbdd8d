//! Dubins paths: the six words, shortest path, path of a given word, sampling and sub-paths.
//!
//! The formulation is Shkel & Lumelsky's, as implemented in Andrew Walker's C library, whose
//! output the tests match: each word has a closed form for its three segment lengths (in units
//! of the turning radius; an arc's normalised length is the angle it turns). Here the closed
//! forms are written with the centres of the four turning circles in world coordinates instead
//! of Walker's rotated frame, which saves computing the angle of the start-goal line.
//!
//! [`shortest`] does not finish every word. The middle segment of each word costs one square
//! root (CSC) or one arc cosine (CCC), and together with the net heading change it gives a lower
//! bound on the word's length; words are finished (one `atan2` each) in the order of their bounds
//! and the search stops as soon as the best length found is no larger than the next bound. The
//! result is the same as comparing all six words.

use alloc::string::ToString;
use alloc::vec::Vec;
use core::f64::consts::TAU;
use core::fmt;
use core::str::FromStr;

use crate::math::{acos, atan2, ceil, floor, mod_two_pi, sin_cos, sqrt};
use crate::{MotionError, Pose2};

/// One of the six Dubins words: the turn directions of the three segments.
///
/// `L` is a left (counter-clockwise) arc, `R` a right (clockwise) arc and `S` a straight line,
/// each arc at the minimum turning radius. `Display` prints the three letters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Word {
    /// Left, straight, left.
    LSL,
    /// Left, straight, right.
    LSR,
    /// Right, straight, left.
    RSL,
    /// Right, straight, right.
    RSR,
    /// Right, left, right.
    RLR,
    /// Left, right, left.
    LRL,
}

/// The kind of one segment of a Dubins path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Segment {
    /// Counter-clockwise arc at the turning radius.
    Left,
    /// Straight line.
    Straight,
    /// Clockwise arc at the turning radius.
    Right,
}

impl Word {
    /// All six words, in the order [`all_paths`] reports them.
    pub const ALL: [Word; 6] = [
        Word::LSL,
        Word::LSR,
        Word::RSL,
        Word::RSR,
        Word::RLR,
        Word::LRL,
    ];

    /// The three segment kinds of this word.
    pub const fn segments(self) -> [Segment; 3] {
        use Segment::{Left, Right, Straight};
        match self {
            Word::LSL => [Left, Straight, Left],
            Word::LSR => [Left, Straight, Right],
            Word::RSL => [Right, Straight, Left],
            Word::RSR => [Right, Straight, Right],
            Word::RLR => [Right, Left, Right],
            Word::LRL => [Left, Right, Left],
        }
    }

    /// The three letters, e.g. `"LSR"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Word::LSL => "LSL",
            Word::LSR => "LSR",
            Word::RSL => "RSL",
            Word::RSR => "RSR",
            Word::RLR => "RLR",
            Word::LRL => "LRL",
        }
    }

    /// Position of this word in [`Word::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Word::LSL => 0,
            Word::LSR => 1,
            Word::RSL => 2,
            Word::RSR => 3,
            Word::RLR => 4,
            Word::LRL => 5,
        }
    }
}

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Word {
    type Err = MotionError;

    /// Parses the three letters (upper case, surrounding white space ignored).
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Word::ALL
            .into_iter()
            .find(|word| word.as_str() == text.trim())
            .ok_or_else(|| MotionError::UnknownWord {
                text: text.to_string(),
            })
    }
}

/// A Dubins path: a start pose, a turning radius, a word and three segment lengths.
///
/// Arc length `s` runs from 0 at the start to [`length`](Self::length) at the end. Headings of
/// sampled poses are normalised to `[0, 2 pi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DubinsPath {
    start: Pose2,
    radius: f64,
    word: Word,
    /// Segment lengths divided by the radius (for arcs: the turned angle in radians).
    normalised: [f64; 3],
}

/// How far below zero the `p^2` of an LSR / RSL word may fall (rounding around tangent circles)
/// and still count as a path with an empty straight segment. The end point then misses the goal
/// by about `p^2 / 4` turning radii.
const TANGENT_SLACK: f64 = 1e-12;

/// Below this length (in turning radii) a vector between two circle centres is treated as zero:
/// the circles coincide and the straight segment has no direction of its own.
const COINCIDENT_CENTRES: f64 = 1e-12;

/// A query in units of the turning radius, with the vectors between the turning circles'
/// centres.
///
/// This is Shkel & Lumelsky's (and Walker's) formulation written in the world frame: Walker
/// rotates the query so that the goal lies on the x axis, which needs the angle of the
/// start-goal line; here every quantity comes from the centres of the four turning circles
/// (left and right of the start and of the goal), so that angle is never computed. For example
/// Walker's LSL `p^2 = 2 + d^2 - 2 cos(alpha - beta) + 2 d (sin alpha - sin beta)` is the squared
/// distance between the two left centres, and its `atan2(cos beta - cos alpha, d + sin alpha -
/// sin beta)` is the direction of that vector in the rotated frame.
#[derive(Clone, Copy, Debug)]
struct Frame {
    /// Start heading.
    start_heading: f64,
    /// Goal heading.
    goal_heading: f64,
    /// From the start's left centre to the goal's left centre (the LSL / LRL vector).
    left_to_left: (f64, f64),
    /// From the start's right centre to the goal's right centre (the RSR / RLR vector).
    right_to_right: (f64, f64),
    /// From the start's left centre to the goal's right centre (the LSR vector).
    left_to_right: (f64, f64),
    /// From the start's right centre to the goal's left centre (the RSL vector).
    right_to_left: (f64, f64),
}

#[inline(always)]
fn squared_norm((x, y): (f64, f64)) -> f64 {
    x * x + y * y
}

/// Direction of `vector`, or `fallback` when it is (numerically) zero.
#[inline(always)]
fn direction_or((x, y): (f64, f64), fallback: f64) -> f64 {
    if x * x + y * y > COINCIDENT_CENTRES * COINCIDENT_CENTRES {
        atan2(y, x)
    } else {
        fallback
    }
}

impl Frame {
    /// `None` for a non-positive or non-finite radius, non-finite poses, or a distance that
    /// overflows once divided by the radius.
    #[inline(always)]
    fn new(from: Pose2, to: Pose2, radius: f64) -> Option<Frame> {
        if !(radius > 0.0 && radius.is_finite() && from.is_finite() && to.is_finite()) {
            return None;
        }
        let dx = (to.x - from.x) / radius;
        let dy = (to.y - from.y) / radius;
        if !(dx * dx + dy * dy).is_finite() {
            return None;
        }
        // The left centre of a pose is one radius to its left: (-sin, cos); the right one is
        // (sin, -cos).
        let (sin_start, cos_start) = sin_cos(from.theta);
        let (sin_goal, cos_goal) = sin_cos(to.theta);
        Some(Frame {
            start_heading: from.theta,
            goal_heading: to.theta,
            left_to_left: (dx - sin_goal + sin_start, dy + cos_goal - cos_start),
            right_to_right: (dx + sin_goal - sin_start, dy - cos_goal + cos_start),
            left_to_right: (dx + sin_goal + sin_start, dy - cos_goal - cos_start),
            right_to_left: (dx - sin_goal - sin_start, dy + cos_goal + cos_start),
        })
    }

    /// Middle segment of every word (`NaN` where the word does not exist), and a lower bound on
    /// each word's normalised length (`+inf` where it does not exist).
    #[inline(always)]
    fn middles_and_bounds(&self) -> ([f64; 6], [f64; 6]) {
        let mut middle = [f64::NAN; 6];
        let mut bound = [f64::INFINITY; 6];
        // Net heading change turning left / right, each in [0, 2 pi).
        let left_turn = mod_two_pi(self.goal_heading - self.start_heading);
        let right_turn = mod_two_pi(self.start_heading - self.goal_heading);
        let least_turn = left_turn.min(right_turn);

        // Same-side words always exist: p is the distance between the two centres. Their end
        // arcs turn by the net heading change modulo 2 pi.
        let left_squared = squared_norm(self.left_to_left);
        let right_squared = squared_norm(self.right_to_right);
        let p = sqrt(left_squared);
        middle[Word::LSL.index()] = p;
        bound[Word::LSL.index()] = p + left_turn;
        let p = sqrt(right_squared);
        middle[Word::RSR.index()] = p;
        bound[Word::RSR.index()] = p + right_turn;

        // Opposite-side words need the centres at least two radii apart (p^2 = |v|^2 - 4 >= 0);
        // tangent circles within rounding still count, with an empty straight segment. Their
        // end arcs turn in opposite senses, so together they turn at least the smaller of the
        // two net heading changes.
        for (word, vector) in [
            (Word::LSR, self.left_to_right),
            (Word::RSL, self.right_to_left),
        ] {
            let p_squared = squared_norm(vector) - 4.0;
            if p_squared >= -TANGENT_SLACK {
                let p = sqrt(p_squared.max(0.0));
                middle[word.index()] = p;
                bound[word.index()] = p + least_turn;
            }
        }

        // CCC words need the same-side centres at most four radii apart. The middle arc is
        // the longer solution (at least pi); the end arcs sum to the heading change plus p
        // modulo 2 pi.
        let cos_rlr = 1.0 - right_squared / 8.0;
        if cos_rlr >= -1.0 {
            let p = mod_two_pi(TAU - acos(cos_rlr));
            middle[Word::RLR.index()] = p;
            bound[Word::RLR.index()] = p + mod_two_pi(self.start_heading - self.goal_heading + p);
        }
        let cos_lrl = 1.0 - left_squared / 8.0;
        if cos_lrl >= -1.0 {
            let p = mod_two_pi(TAU - acos(cos_lrl));
            middle[Word::LRL.index()] = p;
            bound[Word::LRL.index()] = p + mod_two_pi(self.goal_heading - self.start_heading + p);
        }
        (middle, bound)
    }

    /// The three normalised segments of `word`, given its middle segment `p`.
    #[inline(always)]
    fn finish(&self, word: Word, p: f64) -> [f64; 3] {
        let (start, goal) = (self.start_heading, self.goal_heading);
        match word {
            Word::LSL => {
                let direction = direction_or(self.left_to_left, start);
                [
                    mod_two_pi(direction - start),
                    p,
                    mod_two_pi(goal - direction),
                ]
            }
            Word::RSR => {
                let direction = direction_or(self.right_to_right, start);
                [
                    mod_two_pi(start - direction),
                    p,
                    mod_two_pi(direction - goal),
                ]
            }
            Word::LSR => {
                // The straight segment leaves the left circle at the angle of the centre vector
                // v plus atan2(2, p): arg(v (p + 2i)).
                let (x, y) = self.left_to_right;
                let direction = atan2(p * y + 2.0 * x, p * x - 2.0 * y);
                [
                    mod_two_pi(direction - start),
                    p,
                    mod_two_pi(direction - goal),
                ]
            }
            Word::RSL => {
                // arg(v (p - 2i)): the angle of v minus atan2(2, p).
                let (x, y) = self.right_to_left;
                let direction = atan2(p * y - 2.0 * x, p * x + 2.0 * y);
                [
                    mod_two_pi(start - direction),
                    p,
                    mod_two_pi(goal - direction),
                ]
            }
            Word::RLR => {
                let phi = direction_or(self.right_to_right, start);
                let t = mod_two_pi(start - phi + 0.5 * p);
                [t, p, mod_two_pi(start - goal - t + p)]
            }
            Word::LRL => {
                let phi = direction_or(self.left_to_left, start);
                let t = mod_two_pi(phi - start + 0.5 * p);
                [t, p, mod_two_pi(goal - start - t + p)]
            }
        }
    }

    fn word(&self, word: Word) -> Option<[f64; 3]> {
        let (middle, _) = self.middles_and_bounds();
        let p = middle[word.index()];
        if p.is_nan() {
            None
        } else {
            Some(self.finish(word, p))
        }
    }

    #[inline(always)]
    fn shortest(&self) -> Option<(Word, [f64; 3])> {
        let (middle, mut bound) = self.middles_and_bounds();
        let mut best: Option<(Word, [f64; 3])> = None;
        let mut best_length = f64::INFINITY;
        loop {
            let mut next = 0;
            for index in 1..6 {
                if bound[index] < bound[next] {
                    next = index;
                }
            }
            // Stops when no word is left or the smallest bound exceeds the best length.
            if bound[next] == f64::INFINITY || bound[next] > best_length {
                break;
            }
            bound[next] = f64::INFINITY;
            let word = Word::ALL[next];
            let segments = self.finish(word, middle[next]);
            let length = segments[0] + segments[1] + segments[2];
            if length < best_length {
                best_length = length;
                best = Some((word, segments));
            }
        }
        best
    }
}

/// The shortest Dubins path from `from` to `to` with turning radius `radius`.
///
/// `None` when `radius` is not finite and positive or a pose has a non-finite component (and
/// when the distance divided by the radius overflows). For every other input a path exists.
///
/// ```
/// use pmcts_motion::{Pose2, dubins};
///
/// // A U-turn: a quarter circle left, 8 units straight, a quarter circle left.
/// let path = dubins::shortest(Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.0, 10.0, std::f64::consts::PI), 1.0)
///     .unwrap();
/// assert_eq!(path.word().to_string(), "LSL");
/// assert!((path.length() - (8.0 + std::f64::consts::PI)).abs() < 1e-12);
/// ```
#[inline]
pub fn shortest(from: Pose2, to: Pose2, radius: f64) -> Option<DubinsPath> {
    let frame = Frame::new(from, to, radius)?;
    let (word, normalised) = frame.shortest()?;
    Some(DubinsPath {
        start: from,
        radius,
        word,
        normalised,
    })
}

/// The Dubins path of the given `word`, if that word connects the two poses.
///
/// `None` for the same invalid inputs as [`shortest`], and when the word has no solution
/// (CCC words need the poses closer than four turning radii, for example).
pub fn path(from: Pose2, to: Pose2, radius: f64, word: Word) -> Option<DubinsPath> {
    let frame = Frame::new(from, to, radius)?;
    let normalised = frame.word(word)?;
    Some(DubinsPath {
        start: from,
        radius,
        word,
        normalised,
    })
}

/// Every word's path between the two poses, indexed like [`Word::ALL`] (`None` where a word has
/// no solution; all `None` for invalid inputs).
pub fn all_paths(from: Pose2, to: Pose2, radius: f64) -> [Option<DubinsPath>; 6] {
    let Some(frame) = Frame::new(from, to, radius) else {
        return [None; 6];
    };
    let (middle, _) = frame.middles_and_bounds();
    core::array::from_fn(|index| {
        let p = middle[index];
        if p.is_nan() {
            None
        } else {
            let word = Word::ALL[index];
            Some(DubinsPath {
                start: from,
                radius,
                word,
                normalised: frame.finish(word, p),
            })
        }
    })
}

/// A pose in the path's normalised frame (origin at the start position, unit turning radius),
/// with the sine and cosine of its heading.
#[derive(Clone, Copy, Debug)]
struct LocalPose {
    x: f64,
    y: f64,
    heading: f64,
    sin_heading: f64,
    cos_heading: f64,
}

impl LocalPose {
    fn new(x: f64, y: f64, heading: f64) -> LocalPose {
        let (sin_heading, cos_heading) = sin_cos(heading);
        LocalPose {
            x,
            y,
            heading,
            sin_heading,
            cos_heading,
        }
    }

    /// Pose after travelling normalised length `t` along a segment of `kind` from `self`.
    #[inline]
    fn advance(&self, t: f64, kind: Segment) -> (f64, f64, f64) {
        match kind {
            Segment::Left => {
                let (sin_end, cos_end) = sin_cos(self.heading + t);
                (
                    self.x + sin_end - self.sin_heading,
                    self.y - cos_end + self.cos_heading,
                    self.heading + t,
                )
            }
            Segment::Right => {
                let (sin_end, cos_end) = sin_cos(self.heading - t);
                (
                    self.x - sin_end + self.sin_heading,
                    self.y + cos_end - self.cos_heading,
                    self.heading - t,
                )
            }
            Segment::Straight => (
                self.x + self.cos_heading * t,
                self.y + self.sin_heading * t,
                self.heading,
            ),
        }
    }
}

/// Start poses of the three segments, precomputed once for many samples.
#[derive(Clone, Copy, Debug)]
struct SegmentStarts {
    starts: [LocalPose; 3],
}

impl DubinsPath {
    /// A path from explicit parts: start pose, radius, word and the three segment lengths (in
    /// the same units as the positions, not normalised).
    ///
    /// Errors when the start is not finite, the radius is not finite and positive, or a segment
    /// length is negative or not finite.
    pub fn new(
        start: Pose2,
        radius: f64,
        word: Word,
        segment_lengths: [f64; 3],
    ) -> Result<DubinsPath, MotionError> {
        if !start.is_finite() {
            return Err(MotionError::NonFinitePose {
                x: start.x,
                y: start.y,
                theta: start.theta,
            });
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(MotionError::NotPositive {
                name: "radius",
                value: radius,
            });
        }
        for value in segment_lengths {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(MotionError::Negative {
                    name: "segment length",
                    value,
                });
            }
        }
        let normalised = segment_lengths.map(|length| length / radius);
        Ok(DubinsPath {
            start,
            radius,
            word,
            normalised,
        })
    }

    /// The start pose, as given to the constructor (heading not normalised).
    pub fn start(&self) -> Pose2 {
        self.start
    }

    /// The pose at the end of the path (equal to the requested goal up to rounding).
    pub fn end(&self) -> Pose2 {
        self.sample(self.length())
    }

    /// The turning radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The word (turn directions of the three segments).
    pub fn word(&self) -> Word {
        self.word
    }

    /// Total arc length.
    #[inline]
    pub fn length(&self) -> f64 {
        (self.normalised[0] + self.normalised[1] + self.normalised[2]) * self.radius
    }

    /// Arc length of each of the three segments (an arc's length is radius times its angle).
    pub fn segment_lengths(&self) -> [f64; 3] {
        self.normalised.map(|normalised| normalised * self.radius)
    }

    fn segment_starts(&self) -> SegmentStarts {
        let kinds = self.word.segments();
        let first = LocalPose::new(0.0, 0.0, self.start.theta);
        let (x, y, heading) = first.advance(self.normalised[0], kinds[0]);
        let second = LocalPose::new(x, y, heading);
        let (x, y, heading) = second.advance(self.normalised[1], kinds[1]);
        let third = LocalPose::new(x, y, heading);
        SegmentStarts {
            starts: [first, second, third],
        }
    }

    fn world_pose(&self, (x, y, heading): (f64, f64, f64)) -> Pose2 {
        Pose2 {
            x: self.start.x + x * self.radius,
            y: self.start.y + y * self.radius,
            theta: mod_two_pi(heading),
        }
    }

    /// Pose at normalised length `t` in `[0, total]`, with the segment starts precomputed.
    #[inline]
    fn sample_with(&self, starts: &SegmentStarts, t: f64) -> Pose2 {
        let kinds = self.word.segments();
        let [n0, n1, _] = self.normalised;
        let local = if t < n0 {
            starts.starts[0].advance(t, kinds[0])
        } else if t < n0 + n1 {
            starts.starts[1].advance(t - n0, kinds[1])
        } else {
            starts.starts[2].advance(t - n0 - n1, kinds[2])
        };
        self.world_pose(local)
    }

    /// The pose at arc length `s` from the start.
    ///
    /// `s` is clamped to `[0, length]`; a NaN `s` gives a NaN pose. The heading is in
    /// `[0, 2 pi)`.
    pub fn sample(&self, s: f64) -> Pose2 {
        let t = s.clamp(0.0, self.length()) / self.radius;
        let kinds = self.word.segments();
        let [n0, n1, _] = self.normalised;
        let first = LocalPose::new(0.0, 0.0, self.start.theta);
        if t < n0 || t.is_nan() {
            return self.world_pose(first.advance(t, kinds[0]));
        }
        let (x, y, heading) = first.advance(n0, kinds[0]);
        let second = LocalPose::new(x, y, heading);
        if t < n0 + n1 {
            return self.world_pose(second.advance(t - n0, kinds[1]));
        }
        let (x, y, heading) = second.advance(n1, kinds[1]);
        self.world_pose(LocalPose::new(x, y, heading).advance(t - n0 - n1, kinds[2]))
    }

    /// Poses at the given arc lengths, written into `out` (same length as `arc_lengths`).
    ///
    /// Each arc length is clamped to `[0, length]` as in [`sample`](Self::sample).
    pub fn sample_many(&self, arc_lengths: &[f64], out: &mut [Pose2]) -> Result<(), MotionError> {
        if arc_lengths.len() != out.len() {
            return Err(MotionError::LengthMismatch {
                inputs: arc_lengths.len(),
                outputs: out.len(),
            });
        }
        let starts = self.segment_starts();
        let length = self.length();
        for (pose, &s) in out.iter_mut().zip(arc_lengths) {
            *pose = self.sample_with(&starts, s.clamp(0.0, length) / self.radius);
        }
        Ok(())
    }

    fn check_step(step: f64) -> Result<(), MotionError> {
        if step > 0.0 && step.is_finite() {
            Ok(())
        } else {
            Err(MotionError::NotPositive {
                name: "step",
                value: step,
            })
        }
    }

    /// Number of regular samples `0, step, 2 step, ...` strictly before the end (an end closer
    /// than `1e-9 step` to the last regular sample replaces it).
    fn regular_count(&self, step: f64) -> usize {
        let length = self.length();
        let count = ceil(length / step - 1e-9);
        if count > 0.0 { count as usize } else { 0 }
    }

    /// How many poses [`sample_every`](Self::sample_every) produces for `step`.
    pub fn sample_count(&self, step: f64) -> Result<usize, MotionError> {
        Self::check_step(step)?;
        Ok(self.regular_count(step) + 1)
    }

    /// Appends the poses at arc lengths `0, step, 2 step, ...` and the end point to `out`, and
    /// returns how many were appended.
    ///
    /// Consecutive poses are exactly `step` apart along the path except the last pair, which is
    /// at most `step` apart (the end replaces a regular sample closer to it than `1e-9 step`).
    /// A zero-length path gives one pose. Errors when `step` is not finite and positive.
    pub fn sample_every(&self, step: f64, out: &mut Vec<Pose2>) -> Result<usize, MotionError> {
        let count = self.sample_count(step)?;
        out.reserve(count);
        let starts = self.segment_starts();
        let step_normalised = step / self.radius;
        for index in 0..count - 1 {
            out.push(self.sample_with(&starts, index as f64 * step_normalised));
        }
        out.push(self.end());
        Ok(count)
    }

    /// Whether `predicate` holds at every pose [`sample_every`](Self::sample_every) would
    /// produce for `step`, without storing them; stops at the first pose where it fails.
    /// `false` when `step` is not finite and positive.
    pub fn all_samples(&self, step: f64, mut predicate: impl FnMut(Pose2) -> bool) -> bool {
        let Ok(count) = self.sample_count(step) else {
            return false;
        };
        let starts = self.segment_starts();
        let step_normalised = step / self.radius;
        (0..count - 1)
            .all(|index| predicate(self.sample_with(&starts, index as f64 * step_normalised)))
            && predicate(self.end())
    }

    /// Like [`sample_every`](Self::sample_every), into a caller buffer: writes the poses to the
    /// front of `out` and returns how many were written. Errors when `out` is too short.
    pub fn sample_every_into(&self, step: f64, out: &mut [Pose2]) -> Result<usize, MotionError> {
        let count = self.sample_count(step)?;
        if out.len() < count {
            return Err(MotionError::BufferTooSmall {
                needed: count,
                available: out.len(),
            });
        }
        let starts = self.segment_starts();
        let step_normalised = step / self.radius;
        for (index, pose) in out[..count - 1].iter_mut().enumerate() {
            *pose = self.sample_with(&starts, index as f64 * step_normalised);
        }
        out[count - 1] = self.end();
        Ok(count)
    }

    /// Appends the poses at arc lengths `first, first + step, first + 2 step, ...` that are not
    /// past the end (within `1e-9 step`), and returns how many were appended. The end point is
    /// not added unless it falls on that grid.
    ///
    /// This is how a robot samples while driving: with `first = step` it skips the start pose,
    /// which it sampled at the end of the previous path. Errors when `step` is not finite and
    /// positive or `first` is negative or not finite.
    pub fn sample_from(
        &self,
        first: f64,
        step: f64,
        out: &mut Vec<Pose2>,
    ) -> Result<usize, MotionError> {
        Self::check_step(step)?;
        if !(first >= 0.0 && first.is_finite()) {
            return Err(MotionError::Negative {
                name: "first",
                value: first,
            });
        }
        let length = self.length();
        let count = floor((length - first) / step + 1e-9);
        if count.is_nan() || count < 0.0 {
            return Ok(0);
        }
        let count = count as usize + 1;
        out.reserve(count);
        let starts = self.segment_starts();
        for index in 0..count {
            let s = (first + index as f64 * step).min(length);
            out.push(self.sample_with(&starts, s / self.radius));
        }
        Ok(count)
    }

    /// The part of this path between arc lengths `s0` and `s1`, as a path of the same word
    /// (segments outside the window get length zero) starting at `sample(s0)`.
    ///
    /// Both are clamped to `[0, length]`; `None` when either is NaN or `s0 > s1`.
    pub fn sub_path(&self, s0: f64, s1: f64) -> Option<DubinsPath> {
        if s0.is_nan() || s1.is_nan() || s0 > s1 {
            return None;
        }
        let length = self.length();
        let (t0, t1) = (
            s0.clamp(0.0, length) / self.radius,
            s1.clamp(0.0, length) / self.radius,
        );
        let mut segment_begin = 0.0;
        let mut normalised = [0.0; 3];
        for (kept, &segment) in normalised.iter_mut().zip(&self.normalised) {
            let segment_end = segment_begin + segment;
            *kept = (t1.min(segment_end) - t0.max(segment_begin)).max(0.0);
            segment_begin = segment_end;
        }
        let mut start = self.sample(t0 * self.radius);
        if t0 == 0.0 {
            start = self.start;
        }
        Some(DubinsPath {
            start,
            radius: self.radius,
            word: self.word,
            normalised,
        })
    }

    /// The first `s` of this path (`sub_path(0, s)`); `None` when `s` is NaN or negative.
    pub fn truncate(&self, s: f64) -> Option<DubinsPath> {
        self.sub_path(0.0, s)
    }
}
