//! Standard multi-objective benchmark problems.
//!
//! [`DeepSeaTreasure`] (Vamplew et al., "Empirical evaluation methods for multiobjective
//! reinforcement learning algorithms", Machine Learning 84, 2011) is the standard test of whether
//! a method finds non-convex parts of a Pareto front: a submarine starts at the top-left of an
//! 11-row, 10-column sea; ten treasures lie on a stepped sea floor, worth more the farther they
//! are; each move costs one unit of time. The objectives are (treasure value, -time). Its Pareto
//! front has ten points, and most of them lie in concave regions, where no weighted sum of the two
//! objectives prefers them.

use alloc::vec::Vec;

use crate::search::Problem;

/// The row of the treasure in each column (cells below it are rock).
const TREASURE_ROW: [u8; 10] = [1, 2, 3, 4, 4, 4, 7, 7, 9, 10];
/// The value of the treasure in each column.
const TREASURE_VALUE: [f64; 10] = [1.0, 2.0, 3.0, 5.0, 8.0, 16.0, 24.0, 50.0, 74.0, 124.0];
const ROWS: u8 = 11;
const COLS: u8 = 10;

/// The published Pareto front of Deep Sea Treasure as (treasure value, -time) pairs.
pub const DEEP_SEA_TREASURE_FRONT: [(f64, f64); 10] = [
    (1.0, -1.0),
    (2.0, -3.0),
    (3.0, -5.0),
    (5.0, -7.0),
    (8.0, -8.0),
    (16.0, -9.0),
    (24.0, -13.0),
    (50.0, -14.0),
    (74.0, -17.0),
    (124.0, -19.0),
];

/// A move of the submarine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Move {
    /// One row up.
    Up,
    /// One row down.
    Down,
    /// One column left.
    Left,
    /// One column right.
    Right,
}

impl Move {
    /// All four moves.
    pub const ALL: [Self; 4] = [Self::Up, Self::Down, Self::Left, Self::Right];
}

/// The submarine's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SubmarineState {
    /// Row, 0 at the surface.
    pub row: u8,
    /// Column, 0 at the left.
    pub col: u8,
    /// Moves made so far.
    pub time: u16,
    /// The value of the treasure found, once the episode has ended on one.
    pub treasure: Option<u8>,
}

/// The Deep Sea Treasure environment as a [`Problem`] with two objectives,
/// (treasure value, -time).
///
/// An episode ends when a treasure is reached or after `max_time` moves. A move into rock or off
/// the grid leaves the submarine in place but still costs time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeepSeaTreasure {
    /// The most moves of an episode.
    pub max_time: u16,
}

impl Default for DeepSeaTreasure {
    fn default() -> Self {
        Self::new()
    }
}

impl DeepSeaTreasure {
    /// The environment with episodes of at most 100 moves.
    pub const fn new() -> Self {
        Self { max_time: 100 }
    }

    /// The start state: top-left, time 0.
    pub const fn start() -> SubmarineState {
        SubmarineState {
            row: 0,
            col: 0,
            time: 0,
            treasure: None,
        }
    }

    /// The treasure value at `(row, col)`, if a treasure lies there.
    pub fn treasure_at(row: u8, col: u8) -> Option<f64> {
        let column = usize::from(col);
        (column < TREASURE_ROW.len() && TREASURE_ROW[column] == row).then(|| TREASURE_VALUE[column])
    }

    /// Whether the submarine can be at `(row, col)` (inside the grid and not rock).
    pub fn is_water(row: u8, col: u8) -> bool {
        row < ROWS && col < COLS && row <= TREASURE_ROW[usize::from(col)]
    }

    /// The treasure values, by column.
    pub const fn treasure_values() -> [f64; 10] {
        TREASURE_VALUE
    }

    /// The state after `action` (ignoring the episode's end).
    pub fn next(state: &SubmarineState, action: Move) -> SubmarineState {
        let (row, col) = (i16::from(state.row), i16::from(state.col));
        let (row, col) = match action {
            Move::Up => (row - 1, col),
            Move::Down => (row + 1, col),
            Move::Left => (row, col - 1),
            Move::Right => (row, col + 1),
        };
        let mut next = *state;
        next.time = state.time.saturating_add(1);
        if (0..i16::from(ROWS)).contains(&row) && (0..i16::from(COLS)).contains(&col) {
            let (row, col) = (row as u8, col as u8);
            if Self::is_water(row, col) {
                next.row = row;
                next.col = col;
                if Self::treasure_at(row, col).is_some() {
                    next.treasure = Some(col);
                }
            }
        }
        next
    }
}

impl Problem for DeepSeaTreasure {
    type State = SubmarineState;
    type Action = Move;

    fn n_objectives(&self) -> usize {
        2
    }

    fn actions(&self, state: &SubmarineState, actions: &mut Vec<Move>) {
        if !self.is_terminal(state) {
            actions.extend_from_slice(&Move::ALL);
        }
    }

    fn step(
        &mut self,
        state: &SubmarineState,
        action: &Move,
        reward: &mut [f64],
    ) -> SubmarineState {
        let next = Self::next(state, *action);
        reward[0] = match (state.treasure, next.treasure) {
            (None, Some(col)) => TREASURE_VALUE[usize::from(col)],
            _ => 0.0,
        };
        reward[1] = -1.0;
        next
    }

    fn is_terminal(&self, state: &SubmarineState) -> bool {
        state.treasure.is_some() || state.time >= self.max_time
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pareto::non_dominated;
    use alloc::collections::VecDeque;
    use alloc::vec;

    /// Breadth-first search over the grid: the fewest moves to each treasure.
    fn fewest_moves_to_treasures() -> Vec<(f64, f64)> {
        let mut distance = [[u16::MAX; COLS as usize]; ROWS as usize];
        let mut queue = VecDeque::from([DeepSeaTreasure::start()]);
        distance[0][0] = 0;
        let mut found = Vec::new();
        while let Some(state) = queue.pop_front() {
            for action in Move::ALL {
                let next = DeepSeaTreasure::next(&state, action);
                let cell = &mut distance[usize::from(next.row)][usize::from(next.col)];
                if *cell != u16::MAX {
                    continue;
                }
                *cell = next.time;
                if let Some(col) = next.treasure {
                    found.push((TREASURE_VALUE[usize::from(col)], -f64::from(next.time)));
                } else {
                    queue.push_back(next);
                }
            }
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        found
    }

    #[test]
    fn reproduces_the_published_front() {
        let front = fewest_moves_to_treasures();
        assert_eq!(front, DEEP_SEA_TREASURE_FRONT.to_vec());
        let flat: Vec<f64> = front.iter().flat_map(|&(v, t)| [v, t]).collect();
        assert_eq!(non_dominated(&flat, 2), (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn rock_and_edges_block_but_cost_time() {
        let mut problem = DeepSeaTreasure::new();
        let mut reward = [0.0; 2];
        let state = problem.step(&DeepSeaTreasure::start(), &Move::Up, &mut reward);
        assert_eq!((state.row, state.col, state.time), (0, 0, 1));
        assert_eq!(reward, [0.0, -1.0]);
        // Column 1's treasure is at row 2; row 3 is rock.
        let at_treasure_column = SubmarineState {
            row: 1,
            col: 1,
            time: 0,
            treasure: None,
        };
        let next = DeepSeaTreasure::next(&at_treasure_column, Move::Down);
        assert_eq!(next.treasure, Some(1));
        let mut actions = vec![];
        problem.actions(&next, &mut actions);
        assert!(actions.is_empty(), "the episode ends on a treasure");
    }
}
