//! Where the robot may drive: which primitives are admissible, the dead-end lookahead, and what
//! the robot does when nothing is admissible.
//!
//! # Admissibility
//!
//! * **Without a mask** (the paper's rule): a primitive is admissible when its check points (the
//!   start, every sampling interval of arc length, the end) lie in the workspace. The
//!   workspace is a planning convention there, not an obstacle: between two check points the
//!   path may bulge out of it by the sagitta of its arc (21 m at the default 250 m turning
//!   radius and 200 m interval).
//! * **With a mask** (land, a no-go zone): every point of the path must be on an allowed cell
//!   and in the workspace, not only its samples. The path is checked every `s` of arc length,
//!   `s = min(sampling interval / 2, the mask's cell width, its cell height)`, the end
//!   included, and every check point but the start must have a **clearance** of `h = s / 2`:
//!   the square of half-width `h` around it lies in the workspace and on allowed cells. Any
//!   point of the path is within `s / 2` of arc length, so of distance, from a check point,
//!   hence inside that point's square: the whole continuous path is on allowed cells. The
//!   square test is exact for a cell mask, because a square no wider than a cell meets only
//!   the cells of its four corners. The start is where the robot already is; it must itself be
//!   on an allowed cell.
//! * **Lookahead** (on every world unless [`SafeArea::set_lookahead`] limits it to masked
//!   ones): a Dubins vehicle can reach a pose, heading for a coast or the workspace's edge
//!   within its turning radius, from which every motion hits land or leaves the workspace. So
//!   a primitive is admissible only if it also leaves a safe continuation: the left or the right **loiter circle** (the
//!   circle of the turning radius tangent to the end pose) passes the same check, points every
//!   `s` along it. The robot could circle there for ever; no chosen primitive ends in a dead
//!   end.
//!
//! # When nothing is admissible
//!
//! The robot **loiters**: it drives an arc of a safe loiter circle of its pose (at least one
//! sampling interval, so that it keeps sampling, and a whole number of the circle's check
//! intervals, so that the next pose checks the same points) and plans again. A point of a safe
//! circle keeps that circle, so loitering never leaves water. If a whole circle
//! of loitering finds no admissible primitive, the robot takes an **escape path**
//! ([`SafeArea::escape_path`]) to a pose from which a primitive is admissible; if there is none
//! from where it is, it loiters on to the next pose of its circle (one of the circle's check
//! points) that has one ([`SafeArea::arc_to_escape`]): a Dubins escape depends on the heading
//! it starts with, and in a pocket whose way out points one way only some poses of the circle
//! face it. If no pose of the circle has an
//! escape, or the pose has no safe circle at all (a start that the lookahead never checked, a
//! pose given by hand), the planner reports [`SimError::Stuck`] instead of choosing a motion
//! that would leave water; a mission ends there and records it
//! ([`crate::record::MissionEnd::Stuck`]).

use std::f64::consts::TAU;

use pmcts_motion::{DubinsPath, Pose2, Word, Workspace};

use crate::SimError;
use crate::primitives::PrimitiveTable;
use crate::world::{GridSpec, Mask};

/// Which way a loiter circle turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turn {
    /// Counter-clockwise (the circle's centre on the robot's left).
    Left,
    /// Clockwise.
    Right,
}

/// A mask as a raster of allowed cells.
#[derive(Clone, Debug)]
struct Raster {
    grid: GridSpec,
    allowed: Vec<bool>,
    cell: (f64, f64),
}

impl Raster {
    fn of(mask: &dyn Mask) -> Result<Raster, SimError> {
        let grid = mask.cells();
        grid.check_cells("mask")?;
        let allowed: Vec<bool> = (0..grid.len())
            .map(|cell| {
                let (x, y) = grid.centre(cell);
                mask.allows(x, y)
            })
            .collect();
        if !allowed.iter().any(|&a| a) {
            return Err(SimError::config("mask", "allows no cell"));
        }
        Ok(Raster {
            grid,
            allowed,
            cell: grid.cell_size(),
        })
    }

    /// Whether `(x, y)` is on an allowed cell (points outside the raster are not).
    #[inline]
    fn allows(&self, x: f64, y: f64) -> bool {
        let grid = &self.grid;
        if !(x >= grid.x_min && x <= grid.x_max && y >= grid.y_min && y <= grid.y_max) {
            return false;
        }
        let col = (((x - grid.x_min) / self.cell.0) as usize).min(grid.cols - 1);
        let row = (((y - grid.y_min) / self.cell.1) as usize).min(grid.rows - 1);
        self.allowed[row * grid.cols + col]
    }
}

/// The robot's admissible motions in one area: the workspace, the mask (if any) and the
/// primitives' check points. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct SafeArea {
    workspace: Workspace,
    raster: Option<Raster>,
    /// Arc length between check points.
    spacing: f64,
    /// Half-width of the square that must be clear around a check point (0 without a mask).
    clearance: f64,
    /// Added to the clearance where the lookahead promises a safe circle to a later decision,
    /// so that rounding (1e-12 m) cannot turn a promise into a dead end.
    tolerance: f64,
    radius: f64,
    sampling_interval: f64,
    /// Per primitive, its check points in the robot frame (the start first).
    checks: Vec<Vec<[f64; 2]>>,
    /// Per primitive, its end pose in the robot frame.
    ends: Vec<Pose2>,
    /// Check points of the left and right loiter circles, in the robot frame.
    circles: [Vec<[f64; 2]>; 2],
    /// Per primitive, the farthest distance from its start of its check points, and of those
    /// and its end's left loiter circle's check points: without a mask, a start at least that far
    /// inside the workspace admits the primitive without transforming a point (see
    /// [`SafeArea::surely_inside`]).
    reach: Vec<[f64; 2]>,
    /// Whether primitives need a safe loiter circle at their end on an unmasked world too.
    lookahead_always: bool,
    /// Points a motion must keep `separation` metres from (a team's robot: its teammates'
    /// planned samples and last known positions; see [`SafeArea::set_keep_out`]).
    keep_out: Vec<[f64; 2]>,
    /// The separation, squared.
    separation2: f64,
}

impl SafeArea {
    /// The admissible motions of `table`'s primitives in `workspace`, keeping off what `mask`
    /// forbids.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `mask`) for a mask without cells or with no allowed
    /// cell; (key `mission.robot`) if a primitive cannot be sampled.
    pub fn new(
        table: &PrimitiveTable,
        workspace: Workspace,
        mask: Option<&dyn Mask>,
    ) -> Result<SafeArea, SimError> {
        let robot = table.library().robot();
        let interval = robot.sampling_interval();
        let radius = robot.min_turning_radius();
        let raster = mask.map(Raster::of).transpose()?;
        let spacing = match &raster {
            Some(raster) => (0.5 * interval).min(raster.cell.0).min(raster.cell.1),
            None => interval,
        };
        let clearance = if raster.is_some() { 0.5 * spacing } else { 0.0 };
        let origin = Pose2::new(0.0, 0.0, 0.0);
        let mut checks = Vec::with_capacity(table.len());
        let mut ends = Vec::with_capacity(table.len());
        let mut scratch = Vec::new();
        for index in 0..table.len() {
            let path = table.library().path(origin, index).ok_or_else(|| {
                SimError::config(
                    "mission.robot.primitives",
                    format!("primitive {index} has no Dubins path"),
                )
            })?;
            scratch.clear();
            path.sample_every(spacing, &mut scratch)
                .map_err(|error| SimError::config("mission.robot", error.to_string()))?;
            checks.push(scratch.iter().map(|p| [p.x, p.y]).collect());
            ends.push(path.end());
        }
        let n = ((TAU * radius / spacing).ceil() as usize).max(8);
        let circle = |side: f64| -> Vec<[f64; 2]> {
            (0..n)
                .map(|k| {
                    let phi = TAU * k as f64 / n as f64;
                    [radius * phi.sin(), side * radius * (1.0 - phi.cos())]
                })
                .collect()
        };
        let circles = [circle(1.0), circle(-1.0)];
        let reach = primitive_reach(&checks, &ends, &circles[0]);
        Ok(SafeArea {
            workspace,
            raster,
            spacing,
            clearance,
            tolerance: 1e-9
                * (workspace.x_max() - workspace.x_min())
                    .max(workspace.y_max() - workspace.y_min()),
            radius,
            sampling_interval: interval,
            checks,
            ends,
            circles,
            reach,
            lookahead_always: true,
            keep_out: Vec::new(),
            separation2: 0.0,
        })
    }

    /// Makes every check point of a motion but its start (the robot's own pose) keep at least
    /// `separation` metres from each of `points`: a minimum separation from teammates, the
    /// optional admissibility check of a team (see `crate::online`'s team part). With no
    /// points (the default) nothing changes. The check is at the check points (every
    /// sampling interval without a mask, finer with one), so the path between two of them
    /// may come up to half their spacing closer.
    pub fn set_keep_out(&mut self, points: &[[f64; 2]], separation: f64) {
        self.keep_out.clear();
        self.keep_out.extend_from_slice(points);
        self.separation2 = separation * separation;
    }

    /// Whether `(x, y)` keeps the separation from every keep-out point.
    #[inline]
    fn clear_of_keep_out(&self, x: f64, y: f64) -> bool {
        self.keep_out.iter().all(|p| {
            let (dx, dy) = (p[0] - x, p[1] - y);
            dx * dx + dy * dy >= self.separation2
        })
    }

    /// The mask's raster, if any: its grid and allowed flag per cell (row-major).
    pub(crate) fn mask_raster(&self) -> Option<(GridSpec, &[bool])> {
        self.raster
            .as_ref()
            .map(|raster| (raster.grid, raster.allowed.as_slice()))
    }

    /// The workspace.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// Whether the area has a mask (and so the clearance and the lookahead).
    pub fn is_masked(&self) -> bool {
        self.raster.is_some()
    }

    /// Arc length between the check points of a path.
    pub fn check_spacing(&self) -> f64 {
        self.spacing
    }

    /// Whether the robot may be at `(x, y)`: in the workspace and, with a mask, on an allowed
    /// cell (no clearance asked).
    pub fn allows(&self, x: f64, y: f64) -> bool {
        self.workspace.contains(x, y) && self.raster.as_ref().is_none_or(|r| r.allows(x, y))
    }

    /// Whether `(x, y)` is a safe check point: [`SafeArea::allows`] for the square of the
    /// clearance around it.
    #[inline]
    pub fn is_clear(&self, x: f64, y: f64) -> bool {
        self.is_clear_by(x, y, self.clearance)
    }

    #[inline]
    fn is_clear_by(&self, x: f64, y: f64, h: f64) -> bool {
        let Some(raster) = &self.raster else {
            return self.workspace.contains(x, y);
        };
        let (x0, x1, y0, y1) = (x - h, x + h, y - h, y + h);
        self.workspace.contains(x0, y0)
            && self.workspace.contains(x1, y1)
            && raster.allows(x0, y0)
            && raster.allows(x1, y0)
            && raster.allows(x0, y1)
            && raster.allows(x1, y1)
    }

    /// Whether the points `local` (robot frame) are safe from `pose`; with `start_on_water`,
    /// the first one is the start, which needs only to be allowed.
    #[inline]
    fn points_safe(&self, pose: Pose2, local: &[[f64; 2]], start_on_water: bool, h: f64) -> bool {
        let (sin_theta, cos_theta) = pose.theta.sin_cos();
        self.world_points_safe(
            local.iter().map(|p| {
                (
                    pose.x + cos_theta * p[0] - sin_theta * p[1],
                    pose.y + sin_theta * p[0] + cos_theta * p[1],
                )
            }),
            start_on_water,
            h,
        )
    }

    #[inline]
    fn world_points_safe(
        &self,
        mut points: impl Iterator<Item = (f64, f64)>,
        start_on_water: bool,
        h: f64,
    ) -> bool {
        if start_on_water {
            match points.next() {
                Some((x, y)) if self.allows(x, y) => {}
                Some(_) => return false,
                None => return true,
            }
        } else if !self.keep_out.is_empty() {
            // The first point is the start, the robot's own pose: clear of the mask only.
            match points.next() {
                Some((x, y)) if self.is_clear_by(x, y, h) => {}
                Some(_) => return false,
                None => return true,
            }
        }
        if self.keep_out.is_empty() {
            return points.all(|(x, y)| self.is_clear_by(x, y, h));
        }
        points.all(|(x, y)| self.is_clear_by(x, y, h) && self.clear_of_keep_out(x, y))
    }

    /// Whether primitive `index` is admissible from `pose` (with a mask, the lookahead
    /// included).
    pub fn is_admissible(&self, pose: Pose2, index: usize) -> bool {
        let masked = self.is_masked();
        if !masked
            && self.keep_out.is_empty()
            && self.surely_inside(pose, self.reach[index][usize::from(self.looks_ahead())])
        {
            return true;
        }
        self.points_safe(pose, &self.checks[index], masked, self.clearance)
            && (!self.looks_ahead() || self.loiter_turn(pose.compose(self.ends[index])).is_some())
    }

    /// Whether every point within `reach` of `pose`, and so every check point that far from it
    /// however rounded, is inside the workspace: the disc of `reach` plus a margin far above
    /// rounding (1e-9 of the coordinates and of the workspace's span) lies in it. Without a mask
    /// that is what [`SafeArea::is_admissible`] checks point by point, so a start this far from
    /// the edges answers the same at no cost; the others are checked point by point.
    #[inline]
    fn surely_inside(&self, pose: Pose2, reach: f64) -> bool {
        let margin = reach + self.tolerance + 1e-9 * (pose.x.abs() + pose.y.abs() + reach);
        let workspace = &self.workspace;
        pose.x - margin >= workspace.x_min()
            && pose.x + margin <= workspace.x_max()
            && pose.y - margin >= workspace.y_min()
            && pose.y + margin <= workspace.y_max()
    }

    /// Requires the lookahead on every world (`true`, the default) or only on a masked one
    /// (`false`, the rule before; see [`RobotConfig::lookahead`](crate::config::RobotConfig::lookahead)).
    pub fn set_lookahead(&mut self, always: bool) {
        self.lookahead_always = always;
    }

    /// Whether a primitive needs a safe loiter circle at its end.
    fn looks_ahead(&self) -> bool {
        self.lookahead_always || self.is_masked()
    }

    /// Whether a path (e.g. a lawnmower's) is admissible by the same rule as a primitive.
    pub fn is_path_admissible(&self, path: &DubinsPath) -> bool {
        let mut points = Vec::new();
        if path.sample_every(self.spacing, &mut points).is_err() {
            return false;
        }
        let masked = self.is_masked();
        self.world_points_safe(points.iter().map(|p| (p.x, p.y)), masked, self.clearance)
            && (!self.looks_ahead() || self.loiter_turn(path.end()).is_some())
    }

    /// A loiter circle of `pose` whose every check point is safe (with the lookahead's
    /// tolerance): the left one if it is, else the right one, else `None`.
    pub fn loiter_turn(&self, pose: Pose2) -> Option<Turn> {
        self.circle_turn(pose, self.clearance + self.tolerance)
    }

    fn circle_turn(&self, pose: Pose2, h: f64) -> Option<Turn> {
        if self.points_safe(pose, &self.circles[0], false, h) {
            Some(Turn::Left)
        } else if self.points_safe(pose, &self.circles[1], false, h) {
            Some(Turn::Right)
        } else {
            None
        }
    }

    /// Arc length of one loiter step: the fewest of the circle's check-point intervals that
    /// make at least one sampling interval. A whole number of them, so that the pose it ends
    /// at checks its circle at the very points that were checked before: the circle stays
    /// safe as the robot goes round it.
    pub fn loiter_step(&self) -> f64 {
        let unit = self.loiter_circle() / self.circles[0].len() as f64;
        unit * (self.sampling_interval / unit).ceil().max(1.0)
    }

    /// Arc length of a whole loiter circle.
    pub fn loiter_circle(&self) -> f64 {
        TAU * self.radius
    }

    /// An escape from a dead end: the shortest Dubins path (of any of the six words) from
    /// `pose` to one of the goal poses (the centres of a lattice of cells two turning radii
    /// wide, eight headings each) that is admissible, as a primitive is (every point on water, a
    /// safe circle at its end), and from whose end some primitive is admissible. It tries
    /// about 19,000 paths in the paper's world: milliseconds, spent only when the robot would
    /// otherwise be stuck. Where that lattice has none, a finer one (cells one turning radius
    /// wide, sixteen headings: about eight times the paths) is tried, with goals at least two
    /// loiter circles' widths (four turning radii) away: its goals reach narrow channels, such
    /// as a strip between a coast and the workspace's edge, that the coarse lattice's centres
    /// miss, and the distance takes the robot out of the pocket it was trapped in rather than
    /// to another pose of it. `None` if neither has an escape.
    pub fn escape_path(&self, pose: Pose2) -> Option<DubinsPath> {
        self.escape_on_lattice(pose, 2.0 * self.radius, 8, 0.0)
            .or_else(|| self.escape_on_lattice(pose, self.radius, 16, 4.0 * self.radius))
    }

    /// The shortest escape to the goals of a lattice of `cell`-wide cells with `headings`
    /// headings each, at least `min_distance` from `pose` (see [`SafeArea::escape_path`]).
    fn escape_on_lattice(
        &self,
        pose: Pose2,
        cell: f64,
        headings: usize,
        min_distance: f64,
    ) -> Option<DubinsPath> {
        let ws = &self.workspace;
        let (width, height) = (ws.x_max() - ws.x_min(), ws.y_max() - ws.y_min());
        let nx = ((width / cell).floor() as usize).max(1);
        let ny = ((height / cell).floor() as usize).max(1);
        let mut best: Option<DubinsPath> = None;
        for j in 0..ny {
            for i in 0..nx {
                let x = ws.x_min() + (i as f64 + 0.5) * width / nx as f64;
                let y = ws.y_min() + (j as f64 + 0.5) * height / ny as f64;
                if !self.is_clear(x, y) || (x - pose.x).hypot(y - pose.y) < min_distance {
                    continue;
                }
                for k in 0..headings {
                    let goal = Pose2::new(x, y, TAU * k as f64 / headings as f64);
                    let paths = pmcts_motion::dubins::all_paths(pose, goal, self.radius);
                    for path in paths.into_iter().flatten() {
                        let shorter = best.as_ref().is_none_or(|b| path.length() < b.length());
                        if !shorter || path.length() <= 0.0 || !self.is_path_admissible(&path) {
                            continue;
                        }
                        let end = path.end();
                        if (0..self.checks.len()).any(|index| self.is_admissible(end, index)) {
                            best = Some(path);
                        }
                    }
                }
            }
        }
        best
    }

    /// One loiter step from `pose` along its safe circle, if it has one.
    pub fn loiter_path(&self, pose: Pose2) -> Option<DubinsPath> {
        self.loiter_arc(pose, self.loiter_step())
    }

    /// The arc along the safe circle of `pose` to the nearest pose ahead on it, at a whole
    /// number of the circle's check intervals (so that the circle stays checked at the same
    /// points), from which [`SafeArea::escape_path`] has an escape; `None` if no pose of the
    /// circle has one. Up to one escape search per check point: for a robot that has loitered
    /// a whole circle without an admissible primitive and has no escape where it is.
    pub fn arc_to_escape(&self, pose: Pose2) -> Option<DubinsPath> {
        let points = self.circles[0].len();
        let unit = self.loiter_circle() / points as f64;
        (1..points).find_map(|k| {
            let arc = self.loiter_arc(pose, k as f64 * unit)?;
            self.escape_path(arc.end()).is_some().then_some(arc)
        })
    }

    /// An arc of `length` from `pose` along its safe circle, if it has one.
    fn loiter_arc(&self, pose: Pose2, length: f64) -> Option<DubinsPath> {
        // The lookahead promised the circle with a tolerance; here, where the robot already
        // is, the plain clearance is enough.
        let turn = self
            .loiter_turn(pose)
            .or_else(|| self.circle_turn(pose, self.clearance))?;
        let word = match turn {
            Turn::Left => Word::LSL,
            Turn::Right => Word::RSR,
        };
        DubinsPath::new(pose, self.radius, word, [length, 0.0, 0.0]).ok()
    }
}

/// Per primitive, `[reach of its check points, reach of those and of its end's loiter circle]`
/// from its start (robot frame), the distances [`SafeArea::surely_inside`] takes. Only the
/// left circle counts: the lookahead accepts a primitive whose left circle is safe.
fn primitive_reach(checks: &[Vec<[f64; 2]>], ends: &[Pose2], left: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let norm = |p: &[f64; 2]| p[0].hypot(p[1]);
    checks
        .iter()
        .zip(ends)
        .map(|(points, end)| {
            let path = points.iter().map(norm).fold(0.0, f64::max);
            let (sin_theta, cos_theta) = end.theta.sin_cos();
            let circle = left
                .iter()
                .map(|p| {
                    norm(&[
                        end.x + cos_theta * p[0] - sin_theta * p[1],
                        end.y + sin_theta * p[0] + cos_theta * p[1],
                    ])
                })
                .fold(0.0, f64::max);
            [path, path.max(circle)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MissionConfig;
    use crate::world::CellMask;

    /// A 10 km square, 30 x 30 cells, land where `land(row, col)`.
    fn area(land: impl Fn(usize, usize) -> bool) -> SafeArea {
        let grid = GridSpec::over(30, 30, 10_000.0, 10_000.0);
        let allowed = (0..grid.len())
            .map(|cell| !land(cell / 30, cell % 30))
            .collect();
        let mask = CellMask::new(grid, allowed).unwrap();
        let table = PrimitiveTable::new(&MissionConfig::default()).unwrap();
        let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).unwrap();
        SafeArea::new(&table, workspace, Some(&mask)).unwrap()
    }

    #[test]
    fn a_check_point_needs_its_whole_square_on_water() {
        // Land in column 15 only: x in [5000, 5333.3].
        let area = area(|_, col| col == 15);
        assert_eq!(area.check_spacing(), 100.0);
        assert!(area.is_clear(4_940.0, 3_000.0));
        // 40 m from the coast: its 50 m square reaches land.
        assert!(!area.is_clear(4_960.0, 3_000.0));
        assert!(area.allows(4_960.0, 3_000.0));
        assert!(!area.allows(5_100.0, 3_000.0));
        // The workspace's edge is an obstacle too with a mask.
        assert!(!area.is_clear(30.0, 3_000.0));
    }

    /// A stream of uniform numbers in `[0, 1)` drawn from `seed`.
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        use rand_chacha::ChaCha8Rng;
        use rand_core::{RngCore, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A blocky coast: `n` diamond-shaped islands, their centres uniform over the 30 x 30
    /// cells and their radii `min` to `min + span` cells.
    fn islands(uniform: &mut impl FnMut() -> f64, n: usize, min: f64, span: f64) -> SafeArea {
        let islands: Vec<(f64, f64, f64)> = (0..n)
            .map(|_| (uniform() * 30.0, uniform() * 30.0, min + span * uniform()))
            .collect();
        area(|row, col| {
            islands
                .iter()
                .any(|&(r, c, size)| (row as f64 - r).abs() + (col as f64 - c).abs() < size)
        })
    }

    #[test]
    fn without_a_mask_the_reach_shortcut_answers_as_the_check_points_do() {
        // Starts near the edges and corners of the workspace, where the shortcut must give
        // way to the point-by-point rule, and farther in, where it answers alone: both rules
        // (the lookahead on and off) must agree with the check points for every primitive.
        let table = PrimitiveTable::new(&MissionConfig::default()).unwrap();
        let workspace = Workspace::new(-3_000.0, 7_000.0, 2_000.0, 12_000.0).unwrap();
        let mut area = SafeArea::new(&table, workspace, None).unwrap();
        let mut uniform = uniform(17);
        let (mut shortcut, mut rejected) = (0, 0);
        for lookahead in [true, false] {
            area.set_lookahead(lookahead);
            for _ in 0..3_000 {
                let edge = 2_500.0 * uniform();
                let along = 10_000.0 * uniform();
                let (x, y) = match (4.0 * uniform()) as u32 {
                    0 => (-3_000.0 + edge, 2_000.0 + along),
                    1 => (7_000.0 - edge, 2_000.0 + along),
                    2 => (-3_000.0 + along, 2_000.0 + edge),
                    _ => (-3_000.0 + along, 12_000.0 - edge),
                };
                let pose = Pose2::new(x, y, TAU * uniform() - 0.5 * TAU);
                for index in 0..area.ends.len() {
                    let by_points = area.points_safe(pose, &area.checks[index], false, 0.0)
                        && (!lookahead
                            || area.loiter_turn(pose.compose(area.ends[index])).is_some());
                    assert_eq!(
                        area.is_admissible(pose, index),
                        by_points,
                        "{pose:?} {index}"
                    );
                    let reach = area.reach[index][usize::from(lookahead)];
                    shortcut += usize::from(area.surely_inside(pose, reach));
                    rejected += usize::from(!by_points);
                }
            }
        }
        // Both branches ran: the test would not notice a shortcut that never applies.
        assert!(
            shortcut > 10_000 && rejected > 10_000,
            "{shortcut} {rejected}"
        );
    }

    /// The index of the straight primitive of `length`.
    fn straight(area: &SafeArea, length: f64) -> usize {
        (0..area.ends.len())
            .find(|&i| {
                let end = area.ends[i];
                end.y.abs() < 1e-9 && end.theta.abs() < 1e-9 && (end.x - length).abs() < 1e-6
            })
            .expect("a straight primitive")
    }

    #[test]
    fn a_primitive_that_cuts_a_corner_between_its_samples_is_not_admissible() {
        // One land cell, (8, 10): x in [3333.3, 3666.7], y in [2666.7, 3000]. A straight
        // primitive heading south-east along x + y = 6655 cuts 17 m of its north-east corner
        // between its samples at 400 m and 600 m, both on water.
        let area = area(|row, col| row == 8 && col == 10);
        let index = straight(&area, 1_000.0);
        let pose = Pose2::new(3_360.0, 3_295.0, -std::f64::consts::FRAC_PI_4);
        let robot_samples = [400.0, 600.0].map(|s: f64| {
            let d = s / std::f64::consts::SQRT_2;
            (pose.x + d, pose.y - d)
        });
        assert!(robot_samples.iter().all(|&(x, y)| area.allows(x, y)));
        assert!(!area.allows(3_660.0, 2_995.0));
        assert!(!area.is_admissible(pose, index));
        // 300 m further north-east the same primitive passes clear of the cell.
        assert!(area.is_admissible(Pose2::new(3_570.0, 3_505.0, pose.theta), index));
    }

    #[test]
    fn the_lookahead_rejects_primitives_that_end_facing_a_coast() {
        // Land from x = 6666.7 on. A straight 1000 m primitive from x = 5300 ends at 6300,
        // heading at the coast; its loiter circles (tangent to the heading) reach 250 m ahead,
        // to 6550, plus the 50 m clearance: on water. From 5500 they would reach 6800.
        let area = area(|_, col| col >= 20);
        let index = straight(&area, 1_000.0);
        assert!(area.is_admissible(Pose2::new(5_300.0, 5_000.0, 0.0), index));
        assert_eq!(area.loiter_turn(Pose2::new(6_500.0, 5_000.0, 0.0)), None);
        assert!(!area.is_admissible(Pose2::new(5_500.0, 5_000.0, 0.0), index));
        // The path itself (to 6500 + 50 m) would have been on water: only the lookahead
        // rejects it.
        assert!(area.is_clear(6_500.0, 5_000.0));
    }

    #[test]
    fn every_point_of_an_admissible_path_is_on_water() {
        // Random blocky coasts, random poses: whatever is admissible stays on allowed cells
        // along the whole continuous path (checked every metre) and ends with a safe circle.
        let mut uniform = uniform(25);
        let table = PrimitiveTable::new(&MissionConfig::default()).unwrap();
        let mut admitted = 0;
        let mut rejected = 0;
        for _ in 0..20 {
            let area = islands(&mut uniform, 6, 2.0, 5.0);
            for _ in 0..200 {
                let pose = Pose2::new(uniform() * 1e4, uniform() * 1e4, uniform() * TAU);
                if !area.allows(pose.x, pose.y) {
                    continue;
                }
                for index in 0..table.len() {
                    if !area.is_admissible(pose, index) {
                        rejected += 1;
                        continue;
                    }
                    admitted += 1;
                    let path = table.library().path(pose, index).unwrap();
                    let mut points = Vec::new();
                    path.sample_every(1.0, &mut points).unwrap();
                    for p in &points {
                        assert!(area.allows(p.x, p.y), "({}, {}) from {pose:?}", p.x, p.y);
                    }
                    assert!(area.loiter_turn(path.end()).is_some());
                }
            }
        }
        assert!(
            admitted > 1_000 && rejected > 1_000,
            "{admitted} / {rejected}"
        );
    }

    #[test]
    fn a_loiter_step_stays_on_its_circle_and_keeps_it_safe() {
        let area = area(|row, _| row >= 20);
        let pose = Pose2::new(5_000.0, 5_000.0, 1.0);
        let turn = area.loiter_turn(pose).unwrap();
        let path = area.loiter_path(pose).unwrap();
        assert!((path.length() - area.loiter_step()).abs() < 1e-9);
        assert_eq!(area.loiter_turn(path.end()), Some(turn));
        let mut points = Vec::new();
        path.sample_every(10.0, &mut points).unwrap();
        assert!(points.iter().all(|p| area.allows(p.x, p.y)));
    }

    #[test]
    fn loitering_round_a_safe_circle_stays_safe_at_every_step() {
        // From every pose with a safe circle near random coasts: a whole circle of loiter
        // steps, each one still with a safe circle and every metre of it on water.
        let mut uniform = uniform(7);
        let mut circles = 0;
        for _ in 0..10 {
            let area = islands(&mut uniform, 8, 2.0, 4.0);
            let steps = (area.loiter_circle() / area.loiter_step()).floor() as usize;
            for _ in 0..300 {
                let mut pose = Pose2::new(uniform() * 1e4, uniform() * 1e4, uniform() * TAU);
                if area.loiter_turn(pose).is_none() {
                    continue;
                }
                circles += 1;
                for step in 0..2 * steps {
                    let path = area.loiter_path(pose).unwrap_or_else(|| {
                        panic!("no safe circle after {step} steps from {pose:?}")
                    });
                    let mut points = Vec::new();
                    path.sample_every(1.0, &mut points).unwrap();
                    assert!(points.iter().all(|p| area.allows(p.x, p.y)));
                    pose = path.end();
                }
            }
        }
        assert!(circles > 500, "{circles}");
    }

    #[test]
    fn an_escape_path_is_on_water_and_leads_where_a_primitive_is_admissible() {
        // Poses near random coasts from which no primitive is admissible: wherever an escape
        // exists, every metre of it is on water, it ends with a safe circle, and a primitive
        // is admissible from its end.
        let mut uniform = uniform(11);
        let (mut trapped, mut escaped) = (0, 0);
        for _ in 0..10 {
            let area = islands(&mut uniform, 8, 2.0, 4.0);
            let primitives = area.ends.len();
            for _ in 0..400 {
                let pose = Pose2::new(uniform() * 1e4, uniform() * 1e4, uniform() * TAU);
                if !area.allows(pose.x, pose.y)
                    || (0..primitives).any(|index| area.is_admissible(pose, index))
                {
                    continue;
                }
                trapped += 1;
                let Some(path) = area.escape_path(pose) else {
                    continue;
                };
                escaped += 1;
                let mut points = Vec::new();
                path.sample_every(1.0, &mut points).unwrap();
                assert!(points.iter().all(|p| area.allows(p.x, p.y)), "{pose:?}");
                assert!(area.loiter_turn(path.end()).is_some());
                assert!((0..primitives).any(|index| area.is_admissible(path.end(), index)));
            }
        }
        assert!(
            trapped > 50 && escaped > 10,
            "{escaped} of {trapped} trapped poses escaped"
        );
    }

    #[test]
    fn a_mask_without_water_is_an_error_naming_the_mask() {
        let grid = GridSpec::over(2, 2, 1.0, 1.0);
        assert!(CellMask::new(grid, vec![false; 4]).is_err());
    }
}
