//! The communication graph of eq. (6): a link between two UAVs iff they are within D_com.
//!
//! Graph helpers treat the adjacency matrix as directed (row i lists who i hears), so they
//! stay meaningful for a radio with asymmetric drops; for the symmetric matrices of (6) this
//! is the ordinary undirected notion. Missing entries of ragged rows read as "no link".

use crate::frame::Vec3;
use std::collections::VecDeque;

/// Eq. (6): c_ij = 1 iff ‖p_i − p_j‖ ≤ D_com (the boundary is a link). NaN distances are
/// no link.
pub fn in_range(a: &Vec3, b: &Vec3, d_com: f64) -> bool {
    (a - b).norm() <= d_com
}

/// Eq. (6): the adjacency matrix C of `positions`, with c_ii = true (every UAV hears itself,
/// as (41) needs).
pub fn adjacency(positions: &[Vec3], d_com: f64) -> Vec<Vec<bool>> {
    positions
        .iter()
        .enumerate()
        .map(|(i, a)| {
            positions
                .iter()
                .enumerate()
                .map(|(j, b)| i == j || in_range(a, b, d_com))
                .collect()
        })
        .collect()
}

fn link(adj: &[Vec<bool>], i: usize, j: usize) -> bool {
    adj.get(i).and_then(|r| r.get(j)).copied().unwrap_or(false)
}

/// Hop counts from `src` (None = unreachable), following links forward or, with `reverse`,
/// backward.
fn hops_from(adj: &[Vec<bool>], src: usize, reverse: bool) -> Vec<Option<usize>> {
    let mut dist = vec![None; adj.len()];
    let mut queue = VecDeque::new();
    dist[src] = Some(0);
    queue.push_back(src);
    while let Some(i) = queue.pop_front() {
        let di = dist[i].unwrap_or(0);
        for (j, dj) in dist.iter_mut().enumerate() {
            let l = if reverse {
                link(adj, j, i)
            } else {
                link(adj, i, j)
            };
            if l && dj.is_none() {
                *dj = Some(di + 1);
                queue.push_back(j);
            }
        }
    }
    dist
}

/// Whether every node reaches every other (strongly connected). The empty graph and a single
/// node count as connected.
pub fn is_connected(adj: &[Vec<bool>]) -> bool {
    if adj.is_empty() {
        return true;
    }
    hops_from(adj, 0, false).iter().all(Option::is_some)
        && hops_from(adj, 0, true).iter().all(Option::is_some)
}

/// The diameter: the largest shortest-path hop count between two nodes, or `None` when the
/// graph is not connected. 0 for zero or one node. It bounds CBBA's convergence
/// (N_tasks·D rounds, docs/cbba.md).
pub fn diameter(adj: &[Vec<bool>]) -> Option<usize> {
    let mut d = 0;
    for src in 0..adj.len() {
        for h in hops_from(adj, src, false) {
            d = d.max(h?);
        }
    }
    Some(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, gap: f64) -> Vec<Vec3> {
        (0..n)
            .map(|i| Vec3::new(i as f64 * gap, 0.0, 0.0))
            .collect()
    }

    #[test]
    fn range_boundary_is_a_link() {
        let a = Vec3::zeros();
        assert!(in_range(&a, &Vec3::new(3.0, 4.0, 0.0), 5.0));
        assert!(!in_range(&a, &Vec3::new(3.0, 4.0, 0.1), 5.0));
        assert!(!in_range(&a, &Vec3::new(f64::NAN, 0.0, 0.0), 5.0));
    }

    #[test]
    fn adjacency_is_symmetric_with_self_links() {
        let pos = vec![
            Vec3::zeros(),
            Vec3::new(9000.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -20000.0),
        ];
        let c = adjacency(&pos, 10_000.0);
        assert_eq!(
            c,
            vec![
                vec![true, true, false],
                vec![true, true, false],
                vec![false, false, true],
            ]
        );
        assert!(adjacency(&pos, -1.0)
            .iter()
            .enumerate()
            .all(|(i, r)| r.iter().enumerate().all(|(j, &l)| l == (i == j))));
    }

    #[test]
    fn chain_diameter_is_its_length() {
        // 0–1–2–3–4, neighbours 8 km apart, D_com = 10 km.
        let c = adjacency(&line(5, 8000.0), 10_000.0);
        assert!(is_connected(&c));
        assert_eq!(diameter(&c), Some(4));
        // Within range of all: one hop.
        let c = adjacency(&line(5, 1000.0), 10_000.0);
        assert_eq!(diameter(&c), Some(1));
    }

    #[test]
    fn split_graph_is_disconnected() {
        let mut pos = line(3, 5000.0);
        pos.push(Vec3::new(50_000.0, 0.0, 0.0));
        let c = adjacency(&pos, 10_000.0);
        assert!(!is_connected(&c));
        assert_eq!(diameter(&c), None);
    }

    #[test]
    fn trivial_graphs() {
        assert!(is_connected(&[]));
        assert_eq!(diameter(&[]), Some(0));
        let one = adjacency(&[Vec3::zeros()], 1.0);
        assert!(is_connected(&one));
        assert_eq!(diameter(&one), Some(0));
    }

    #[test]
    fn directed_links_need_both_ways() {
        // 0 hears 1 but 1 does not hear 0: not strongly connected.
        let c = vec![vec![true, true], vec![false, true]];
        assert!(!is_connected(&c));
        assert_eq!(diameter(&c), None);
        // A directed ring 0→1→2→0 is strongly connected with diameter 2.
        let ring = vec![
            vec![true, true, false],
            vec![false, true, true],
            vec![true, false, true],
        ];
        assert!(is_connected(&ring));
        assert_eq!(diameter(&ring), Some(2));
    }

    #[test]
    fn ragged_rows_do_not_panic() {
        let c = vec![vec![true, true, true], vec![true], vec![]];
        assert!(!is_connected(&c));
        assert_eq!(diameter(&c), None);
    }
}
