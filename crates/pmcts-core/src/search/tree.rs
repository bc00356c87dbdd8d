//! The search tree's arena: nodes in one `Vec` addressed by [`NodeId`], the children of a node in
//! one contiguous block, and the statistics (visits, reward sums, mean returns, incoming actions)
//! in flat arrays indexed by the same id.

use alloc::vec;
use alloc::vec::Vec;

/// The index of a node in the search tree's arena. The root is always `NodeId(0)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The root of the tree.
    pub const ROOT: Self = Self(0);

    /// The node's position in the arena: the index of its entry in each of the tree's arrays.
    #[inline]
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// `Node::n_children` of a node whose children are not listed yet (it was never reached with
/// expansion allowed).
const UNLISTED: u32 = u32::MAX;

/// A node's place in the tree and its visit count.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    /// The first child; the others follow it contiguously.
    pub(crate) first_child: NodeId,
    /// The number of children, or `UNLISTED`.
    pub(crate) n_children: u32,
    /// Children `0..n_expanded` (counted from `first_child`) have been tried.
    pub(crate) n_expanded: u32,
    /// Iterations whose tree path went through the node.
    pub(crate) n_visits: u32,
}

impl Node {
    /// A node never visited, its children not listed.
    const NEW: Self = Self {
        first_child: NodeId::ROOT,
        n_children: UNLISTED,
        n_expanded: 0,
        n_visits: 0,
    };

    /// Whether the node's children have been listed.
    #[inline]
    pub(crate) fn is_listed(&self) -> bool {
        self.n_children != UNLISTED
    }

    /// The child `offset` places after the first one.
    #[inline]
    pub(crate) fn child(&self, offset: u32) -> NodeId {
        NodeId(self.first_child.0 + offset)
    }
}

/// The arena tree of a search, for problems with actions of type `A`.
#[derive(Clone, Debug)]
pub(crate) struct Tree<A> {
    /// The number of objectives `D`.
    n_objectives: usize,
    nodes: Vec<Node>,
    /// Row-major per node: `reward_sums[i * D..(i + 1) * D]`.
    reward_sums: Vec<f64>,
    /// Row-major per node, `reward_sums` divided by `n_visits`, updated at every visit so that a
    /// selection reads its children's means instead of dividing (not kept for the root, whose
    /// mean no selection reads).
    mean_returns: Vec<f64>,
    /// The action leading to node `i` is `incoming[i - 1]` (the root has none).
    incoming: Vec<A>,
}

impl<A: Clone> Tree<A> {
    /// A tree with only a root, for rewards of `n_objectives` objectives.
    pub(crate) fn new(n_objectives: usize) -> Self {
        let mut tree = Self {
            n_objectives,
            nodes: Vec::new(),
            reward_sums: Vec::new(),
            mean_returns: Vec::new(),
            incoming: Vec::new(),
        };
        tree.clear();
        tree
    }

    /// Leaves only an unvisited root, keeping the allocations.
    pub(crate) fn clear(&mut self) {
        self.nodes.clear();
        self.reward_sums.clear();
        self.mean_returns.clear();
        self.incoming.clear();
        self.nodes.push(Node::NEW);
        self.reward_sums.resize(self.n_objectives, 0.0);
        self.mean_returns.resize(self.n_objectives, 0.0);
    }

    /// The number of objectives `D`.
    #[inline]
    pub(crate) fn n_objectives(&self) -> usize {
        self.n_objectives
    }

    /// The number of nodes (at least 1, the root).
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The node `id`.
    #[inline]
    pub(crate) fn node(&self, id: NodeId) -> Node {
        self.nodes[id.index()]
    }

    /// How many iterations went through `id`, or `None` if there is no such node.
    pub(crate) fn n_visits(&self, id: NodeId) -> Option<u64> {
        self.nodes.get(id.index()).map(|n| u64::from(n.n_visits))
    }

    /// The sums of the returns backed up through `id`, one per objective.
    #[inline]
    pub(crate) fn reward_sum(&self, id: NodeId) -> &[f64] {
        let d = self.n_objectives;
        &self.reward_sums[id.index() * d..(id.index() + 1) * d]
    }

    /// The action that leads to `id` (not the root).
    #[inline]
    pub(crate) fn incoming(&self, id: NodeId) -> &A {
        &self.incoming[id.index() - 1]
    }

    /// The children of the listed node `parent`, in order.
    #[inline]
    pub(crate) fn children(&self, parent: &Node) -> &[Node] {
        let first = parent.first_child.index();
        &self.nodes[first..first + parent.n_children as usize]
    }

    /// The mean returns (reward sums divided by visits) of the children of the listed node
    /// `parent`, row-major in the children's order; 0 for a child never visited.
    #[inline]
    pub(crate) fn children_mean_returns(&self, parent: &Node) -> &[f64] {
        let d = self.n_objectives;
        let first = parent.first_child.index();
        &self.mean_returns[first * d..(first + parent.n_children as usize) * d]
    }

    /// Makes `actions` (emptied) the unvisited children of `parent`; false, leaving everything
    /// as it was, if the arena would outgrow `NodeId`.
    pub(crate) fn list_children(&mut self, parent: NodeId, actions: &mut Vec<A>) -> bool {
        let first = self.nodes.len();
        let count = actions.len();
        if first + count >= UNLISTED as usize {
            return false;
        }
        self.nodes.extend(core::iter::repeat_n(Node::NEW, count));
        self.reward_sums
            .resize((first + count) * self.n_objectives, 0.0);
        self.mean_returns
            .resize((first + count) * self.n_objectives, 0.0);
        self.incoming.append(actions);
        let node = &mut self.nodes[parent.index()];
        node.first_child = NodeId(first as u32);
        node.n_children = count as u32;
        true
    }

    /// Tries the untried child `pick` of `parent` (`n_expanded <= pick < n_children`): its
    /// action moves to the next untried place, which becomes tried and is returned.
    #[inline]
    pub(crate) fn expand(&mut self, parent: NodeId, pick: u32) -> NodeId {
        let node = &mut self.nodes[parent.index()];
        let (next, picked) = (node.child(node.n_expanded), node.child(pick));
        node.n_expanded += 1;
        self.incoming.swap(next.index() - 1, picked.index() - 1);
        next
    }

    /// Counts one more visit of the root and adds `value` (one value per objective) to its
    /// reward sums.
    #[inline]
    pub(crate) fn record_root_visit(&mut self, value: &[f64]) {
        debug_assert_eq!(value.len(), self.n_objectives);
        let d = value.len();
        let root = &mut self.nodes[NodeId::ROOT.index()];
        root.n_visits = root.n_visits.saturating_add(1);
        add_assign(&mut self.reward_sums[..d], value);
    }

    /// Counts one more visit of `id` (not the root), adds `value` (one value per objective) to
    /// its reward sums and updates its mean returns.
    #[inline]
    pub(crate) fn record_visit(&mut self, id: NodeId, value: &[f64]) {
        debug_assert_eq!(value.len(), self.n_objectives);
        let d = value.len();
        let node = &mut self.nodes[id.index()];
        node.n_visits = node.n_visits.saturating_add(1);
        let n_visits = f64::from(node.n_visits);
        let sums = &mut self.reward_sums[id.index() * d..][..d];
        add_assign(sums, value);
        let means = &mut self.mean_returns[id.index() * d..][..d];
        for (mean, &sum) in means.iter_mut().zip(sums.iter()) {
            *mean = sum / n_visits;
        }
    }

    /// Makes the subtree under `kept_root` the whole tree, `kept_root` its root, with every
    /// node's statistics and incoming action kept.
    pub(crate) fn keep_subtree(&mut self, kept_root: NodeId) {
        let mut nodes = Vec::with_capacity(self.nodes.len());
        let mut reward_sums = Vec::with_capacity(self.reward_sums.len());
        let mut mean_returns = Vec::with_capacity(self.mean_returns.len());
        let mut incoming = Vec::with_capacity(self.incoming.len());
        // Breadth first: when a node is processed its children get one contiguous block.
        let mut order: Vec<NodeId> = vec![kept_root];
        let mut position = 0;
        while position < order.len() {
            let old = order[position];
            let mut node = self.node(old);
            if node.is_listed() {
                let new_first = NodeId(order.len() as u32);
                for offset in 0..node.n_children {
                    order.push(node.child(offset));
                }
                node.first_child = new_first;
            }
            nodes.push(node);
            reward_sums.extend_from_slice(self.reward_sum(old));
            let d = self.n_objectives;
            mean_returns.extend_from_slice(&self.mean_returns[old.index() * d..][..d]);
            if position > 0 {
                incoming.push(self.incoming(old).clone());
            }
            position += 1;
        }
        self.nodes = nodes;
        self.reward_sums = reward_sums;
        self.mean_returns = mean_returns;
        self.incoming = incoming;
    }
}

/// Adds `value` to `sum` component by component.
#[inline]
pub(crate) fn add_assign(sum: &mut [f64], value: &[f64]) {
    for (s, &v) in sum.iter_mut().zip(value) {
        *s += v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listed_children_are_contiguous_and_tried_in_pick_order() {
        let mut tree: Tree<char> = Tree::new(1);
        let mut actions = vec!['a', 'b', 'c'];
        assert!(tree.list_children(NodeId::ROOT, &mut actions));
        assert!(actions.is_empty());
        let root = tree.node(NodeId::ROOT);
        assert_eq!((root.first_child, root.n_children), (NodeId(1), 3));
        // Trying 'c' first moves it to the first untried place.
        assert_eq!(tree.expand(NodeId::ROOT, 2), NodeId(1));
        assert_eq!(tree.node(NodeId::ROOT).n_expanded, 1);
        let order: Vec<char> = (1..4).map(|i| *tree.incoming(NodeId(i))).collect();
        assert_eq!(order, ['c', 'b', 'a']);
    }

    #[test]
    fn a_kept_subtree_keeps_its_statistics_and_contiguous_children() {
        let mut tree: Tree<char> = Tree::new(2);
        tree.list_children(NodeId::ROOT, &mut vec!['a', 'b']); // nodes 1, 2
        tree.list_children(NodeId(2), &mut vec!['x', 'y']); // nodes 3, 4
        tree.list_children(NodeId(1), &mut vec!['p']); // node 5, dropped with 'a'
        tree.list_children(NodeId(4), &mut vec!['q']); // node 6
        tree.record_visit(NodeId(2), &[1.0, 2.0]);
        tree.record_visit(NodeId(4), &[3.0, 4.0]);
        tree.record_visit(NodeId(6), &[5.0, 6.0]);
        tree.keep_subtree(NodeId(2));
        assert_eq!(tree.len(), 4);
        let root = tree.node(NodeId::ROOT);
        assert_eq!(
            (root.first_child, root.n_children, root.n_visits),
            (NodeId(1), 2, 1)
        );
        assert_eq!(tree.reward_sum(NodeId::ROOT), [1.0, 2.0]);
        assert_eq!(
            (*tree.incoming(NodeId(1)), *tree.incoming(NodeId(2))),
            ('x', 'y')
        );
        assert!(!tree.node(NodeId(1)).is_listed());
        assert_eq!(tree.node(NodeId(2)).first_child, NodeId(3));
        assert_eq!(tree.reward_sum(NodeId(2)), [3.0, 4.0]);
        assert_eq!(*tree.incoming(NodeId(3)), 'q');
        assert_eq!(tree.reward_sum(NodeId(3)), [5.0, 6.0]);
        assert_eq!(tree.n_visits(NodeId(4)), None);
    }
}
