//! Fast neighbour searches against the brute-force oracle.

use codim::neighbors::{BruteForce, CellGrid, NeighborLists, NeighborSearch, RStarSearch};
use nalgebra::Vector3;
use proptest::prelude::*;

fn cloud() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..300).prop_map(|v| {
        v.into_iter()
            .map(|(a, b, c)| Vector3::new(a, b, c))
            .collect()
    })
}

proptest! {
    #[test]
    fn rstar_and_cell_grid_match_brute_force(points in cloud(), r in 0.01f64..0.8, cell_factor in 0.3f64..2.0) {
        let brute = BruteForce::new(&points);
        let tree = RStarSearch::new(&points);
        let grid = CellGrid::new(&points, r * cell_factor);
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for x in points.iter().take(50) {
            brute.within(x, r, &mut a);
            tree.within(x, r, &mut b);
            grid.within(x, r, &mut c);
            prop_assert_eq!(&a, &b);
            prop_assert_eq!(&a, &c);
        }
        // Also at points that are not members.
        let probe = Vector3::new(0.123, -0.456, 0.789);
        brute.within(&probe, r, &mut a);
        grid.within(&probe, r, &mut c);
        prop_assert_eq!(&a, &c);
    }

    /// `any_within` visits exactly the points `within` finds, each once with its position,
    /// and stops at the first that the visitor accepts.
    #[test]
    fn any_within_visits_the_neighbours_and_stops_when_told(points in cloud(), r in 0.01f64..0.8, cell_factor in 0.3f64..2.0, stop in 0usize..40) {
        let brute = BruteForce::new(&points);
        let grid = CellGrid::new(&points, r * cell_factor);
        let mut want = Vec::new();
        for x in points.iter().take(30) {
            brute.within(x, r, &mut want);
            let mut seen = Vec::new();
            let stopped = grid.any_within(x, r, |q, y| {
                assert_eq!(*y, points[q]);
                seen.push(q);
                false
            });
            prop_assert!(!stopped);
            seen.sort_unstable();
            prop_assert_eq!(&seen, &want);
            let mut count = 0;
            let stopped = grid.any_within(x, r, |_, _| {
                count += 1;
                count > stop
            });
            prop_assert_eq!(stopped, want.len() > stop);
            prop_assert_eq!(count, want.len().min(stop + 1));
        }
    }
}

#[test]
fn duplicate_points_are_all_found_and_boundary_is_strict() {
    let p = vec![
        Vector3::zeros(),
        Vector3::zeros(),
        Vector3::new(0.5, 0.0, 0.0),
    ];
    for s in [
        Box::new(BruteForce::new(&p)) as Box<dyn NeighborSearch>,
        Box::new(RStarSearch::new(&p)),
        Box::new(CellGrid::new(&p, 0.5)),
    ] {
        let mut out = Vec::new();
        s.within(&Vector3::zeros(), 0.5, &mut out);
        assert_eq!(
            out,
            vec![0, 1],
            "distance exactly h is outside (|x_p − x_q| < h)"
        );
    }
}

#[test]
fn neighbor_lists_rows_match_queries() {
    // Spacing 0.25 is exact in binary, so |x_p − x_q| = 1 is exactly the (excluded) radius.
    let p: Vec<_> = (0..100)
        .map(|i| Vector3::new(i as f64 * 0.25, 0.0, 0.0))
        .collect();
    let g = CellGrid::new(&p, 1.0);
    let l = NeighborLists::build(&g, &p, 1.0);
    assert_eq!(l.len(), 100);
    assert_eq!(l.of(0), &[0, 1, 2, 3]);
    assert_eq!(l.of(50), &[47, 48, 49, 50, 51, 52, 53]);
}
