//! Every spatial index returns the same bits as brute force: same indices, same order, same
//! squared distances, for radius and k-nearest queries, in f32 and f64; plus the edge cases
//! of the shared semantics. The grid's cursor (batch radius queries) returns the same bits
//! as the grid's own radius query.

use proptest::prelude::*;
use pss_core::spatial::batch::CellOrder;
use pss_core::spatial::{BruteForce, DynamicIndex, KdTreeIndex, UniformGrid};
use pss_core::{CoreError, Neighbour, Point3, Real, SpatialIndex};

/// A result as comparable bits: (index, dist2 bits in f64, exact for f32 too).
fn bits<S: Real>(out: &[Neighbour<S>]) -> Vec<(usize, u64)> {
    out.iter()
        .map(|n| (n.index, n.dist2.as_f64().to_bits()))
        .collect()
}

fn p<S: Real>(x: f64, y: f64, z: f64) -> Point3<S> {
    Point3::new(S::of_f64(x), S::of_f64(y), S::of_f64(z))
}

/// One of the shapes that stress an index, as raw f64 triples.
fn shape() -> impl Strategy<Value = Vec<[f64; 3]>> {
    let coord = -1.0f64..1.0;
    let lattice = (-4i32..4).prop_map(|v| f64::from(v) * 0.25);
    prop_oneof![
        // Uniform.
        prop::collection::vec([coord.clone(), coord.clone(), coord.clone()], 0..120),
        // A coarse lattice: many duplicates and exact distance ties.
        prop::collection::vec([lattice.clone(), lattice.clone(), lattice], 0..120),
        // Collinear.
        prop::collection::vec(coord.clone(), 0..80)
            .prop_map(|ts| { ts.into_iter().map(|t| [t, 0.5 * t + 0.25, -t]).collect() }),
        // Planar.
        prop::collection::vec([coord.clone(), coord.clone()], 0..120).prop_map(|uv| uv
            .into_iter()
            .map(|[u, v]| [u, v, 0.3 * u - 0.7 * v])
            .collect()),
        // Clustered: tight clumps far apart.
        prop::collection::vec(
            (0usize..3, [-1e-4f64..1e-4, -1e-4f64..1e-4, -1e-4f64..1e-4]),
            0..120
        )
        .prop_map(|v| {
            let centres = [[0.0, 0.0, 0.0], [0.9, -0.4, 0.2], [0.9, -0.4, 0.2001]];
            v.into_iter()
                .map(|(c, d)| {
                    [
                        centres[c][0] + d[0],
                        centres[c][1] + d[1],
                        centres[c][2] + d[2],
                    ]
                })
                .collect()
        }),
    ]
}

/// A point set: a shape, scaled and shifted, with a few non-finite points mixed in.
fn point_set() -> impl Strategy<Value = Vec<[f64; 3]>> {
    (
        shape(),
        prop::sample::select(vec![1e-3, 1.0, 1e3]),
        [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0],
        prop::collection::vec((any::<prop::sample::Index>(), 0usize..3), 0..3),
    )
        .prop_map(|(mut pts, scale, shift, bad)| {
            for q in &mut pts {
                for a in 0..3 {
                    q[a] = q[a] * scale + shift[a] * scale;
                }
            }
            for (at, which) in bad {
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][which];
                let i = at.index(pts.len() + 1);
                pts.insert(i, [0.1, v, 0.2]);
            }
            pts
        })
}

/// How a query is chosen: free, on a data point, or with a radius that is exactly a
/// distance in the set (the boundary of the inclusive predicate).
#[derive(Clone, Debug)]
struct Query {
    at: prop::sample::Index,
    offset: [f64; 3],
    on_point: bool,
    radius: RadiusKind,
    k: usize,
}

#[derive(Clone, Debug)]
enum RadiusKind {
    Free(f64),
    ToPoint(prop::sample::Index),
    Zero,
    Invalid(f64),
}

fn query() -> impl Strategy<Value = Query> {
    let radius = prop_oneof![
        4 => (0.0f64..1.5).prop_map(RadiusKind::Free),
        4 => any::<prop::sample::Index>().prop_map(RadiusKind::ToPoint),
        1 => Just(RadiusKind::Zero),
        1 => prop::sample::select(vec![-1.0, f64::NAN, f64::INFINITY]).prop_map(RadiusKind::Invalid),
    ];
    (
        any::<prop::sample::Index>(),
        [-0.5f64..0.5, -0.5f64..0.5, -0.5f64..0.5],
        any::<bool>(),
        radius,
        0usize..25,
    )
        .prop_map(|(at, offset, on_point, radius, k)| Query {
            at,
            offset,
            on_point,
            radius,
            k,
        })
}

/// The query point and radius in `S`, relative to the set's scale.
fn realise<S: Real>(q: &Query, pts: &[Point3<S>], scale: f64) -> (Point3<S>, S) {
    let base = if pts.is_empty() {
        p::<S>(0.0, 0.0, 0.0)
    } else {
        pts[q.at.index(pts.len())]
    };
    let query = if q.on_point {
        base
    } else {
        let o = q.offset.map(|d| S::of_f64(d * scale));
        Point3::new(base.x + o[0], base.y + o[1], base.z + o[2])
    };
    let radius = match &q.radius {
        RadiusKind::Free(r) => S::of_f64(r * scale),
        RadiusKind::ToPoint(i) if !pts.is_empty() => {
            (pts[i.index(pts.len())] - query).norm_squared().sqrt()
        }
        RadiusKind::ToPoint(_) | RadiusKind::Zero => S::zero(),
        RadiusKind::Invalid(r) => S::of_f64(*r),
    };
    (query, radius)
}

/// Checks every index against brute force over `raw`, and the dynamic index after the
/// removals in `remove` (a mask over the finite points' ids) and re-insertions.
fn check<S: Real>(
    raw: &[[f64; 3]],
    queries: &[Query],
    cell: f64,
    remove: &[bool],
) -> Result<(), TestCaseError> {
    let pts: Vec<Point3<S>> = raw.iter().map(|c| p::<S>(c[0], c[1], c[2])).collect();
    let finite: Vec<[f64; 3]> = raw
        .iter()
        .copied()
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .collect();
    let scale = finite
        .iter()
        .flatten()
        .fold(1e-3f64, |m, v| m.max(v.abs()))
        .min(1e3);
    let brute = BruteForce::new(&pts);
    let kd = KdTreeIndex::new(&pts);
    let cell_size = S::of_f64(cell * scale);
    let grid = UniformGrid::new(&pts, cell_size).map_err(|e| TestCaseError::fail(e.to_string()))?;

    // The dynamic index: insert the finite points, remove some, re-insert a few of those.
    let mut dynamic =
        DynamicIndex::new(cell_size).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut live: Vec<Point3<S>> = Vec::new();
    for q in &pts {
        match dynamic.insert(*q) {
            Ok(id) => {
                prop_assert_eq!(id, live.len());
                live.push(*q);
            }
            Err(CoreError::NonFinite { .. }) => {
                prop_assert!(!q.iter().all(|c| c.is_finite_value()))
            }
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        }
    }
    let nan = p::<S>(f64::NAN, 0.0, 0.0);
    let mut reinserted = 0;
    for (id, &gone) in remove.iter().enumerate().take(live.len()) {
        if gone {
            let at = live[id];
            prop_assert!(dynamic.remove(id));
            prop_assert!(!dynamic.remove(id));
            prop_assert_eq!(dynamic.position(id), None);
            live[id] = nan;
            if reinserted < 5 {
                reinserted += 1;
                let new_id = dynamic
                    .insert(at)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(new_id, live.len());
                live.push(at);
            }
        }
    }
    let live_brute = BruteForce::new(&live);
    prop_assert_eq!(dynamic.len(), live_brute.len());
    prop_assert_eq!(kd.len(), brute.len());
    prop_assert_eq!(grid.len(), brute.len());

    let (mut want, mut got) = (Vec::new(), Vec::new());
    // One cursor over all the queries, so that later ones may reuse the block of earlier ones.
    let mut cursor = grid.cursor();
    for q in queries {
        let (query, radius) = realise(q, &pts, scale);
        brute.radius(&query, radius, &mut want);
        // Twice: the second time the block is certainly held.
        for pass in 0..2 {
            cursor.radius(&query, radius, &mut got);
            prop_assert_eq!(
                bits(&got),
                bits(&want),
                "grid cursor (pass {}) radius {:?} r={:?}",
                pass,
                query,
                radius
            );
        }
        for (name, index) in [("kdtree", &kd as &dyn SpatialIndex<S>), ("grid", &grid)] {
            index.radius(&query, radius, &mut got);
            prop_assert_eq!(
                bits(&got),
                bits(&want),
                "{} radius {:?} r={:?}",
                name,
                query,
                radius
            );
        }
        // The unordered answer: the same points, so the same once sorted.
        kd.radius_unordered(&query, radius, &mut got);
        pss_core::spatial::sort_neighbours(&mut got);
        prop_assert_eq!(
            bits(&got),
            bits(&want),
            "kdtree unordered {:?} r={:?}",
            query,
            radius
        );
        brute.knn(&query, q.k, &mut want);
        if query.iter().all(|c| c.is_finite_value()) {
            prop_assert_eq!(want.len(), q.k.min(brute.len()));
        }
        for (name, index) in [("kdtree", &kd as &dyn SpatialIndex<S>), ("grid", &grid)] {
            index.knn(&query, q.k, &mut got);
            prop_assert_eq!(
                bits(&got),
                bits(&want),
                "{} knn {:?} k={}",
                name,
                query,
                q.k
            );
        }
        live_brute.radius(&query, radius, &mut want);
        dynamic.radius(&query, radius, &mut got);
        prop_assert_eq!(
            bits(&got),
            bits(&want),
            "dynamic radius {:?} r={:?}",
            query,
            radius
        );
        live_brute.knn(&query, q.k, &mut want);
        dynamic.knn(&query, q.k, &mut got);
        prop_assert_eq!(bits(&got), bits(&want), "dynamic knn {:?} k={}", query, q.k);
    }
    Ok(())
}

fn case() -> impl Strategy<Value = (Vec<[f64; 3]>, Vec<Query>, f64, Vec<bool>)> {
    (
        point_set(),
        prop::collection::vec(query(), 1..12),
        prop::sample::select(vec![0.01, 0.05, 0.2, 0.5, 1.0, 3.0]),
        prop::collection::vec(prop::bool::weighted(0.3), 0..130),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn spatial_indexes_agree_f64((pts, queries, cell, remove) in case()) {
        check::<f64>(&pts, &queries, cell, &remove)?;
    }

    #[test]
    fn spatial_indexes_agree_f32((pts, queries, cell, remove) in case()) {
        check::<f32>(&pts, &queries, cell, &remove)?;
    }
}

/// All four indexes over `pts`, the dynamic one with cells of `cell`.
fn all<S: Real>(pts: &[Point3<S>], cell: f64) -> Vec<(&'static str, Box<dyn SpatialIndex<S>>)> {
    let finite: Vec<Point3<S>> = pts
        .iter()
        .copied()
        .filter(|p| p.iter().all(|c| c.is_finite_value()))
        .collect();
    vec![
        ("brute", Box::new(BruteForce::new(pts))),
        ("kdtree", Box::new(KdTreeIndex::new(pts))),
        (
            "grid",
            Box::new(UniformGrid::new(pts, S::of_f64(cell)).unwrap()),
        ),
        (
            "dynamic",
            Box::new(DynamicIndex::from_points(&finite, S::of_f64(cell)).unwrap()),
        ),
    ]
}

fn edge_cases<S: Real>() {
    let mut out = vec![Neighbour {
        index: 99,
        dist2: S::one(),
    }];
    // Empty set.
    for (name, index) in all::<S>(&[], 0.5) {
        assert!(index.is_empty(), "{name}");
        index.radius(&p(0.0, 0.0, 0.0), S::one(), &mut out);
        assert!(out.is_empty(), "{name}");
        index.knn(&p(0.0, 0.0, 0.0), 3, &mut out);
        assert!(out.is_empty(), "{name}");
    }
    let pts = vec![
        p::<S>(0.0, 0.0, 0.0),
        p(1.0, 0.0, 0.0),
        p(0.0, 0.0, 0.0),
        p(0.0, 1.0, 0.0),
        p(0.0, 0.0, 0.0),
    ];
    for (name, index) in all(&pts, 0.5) {
        // k larger than n: every point, in order.
        index.knn(&p(0.1, 0.0, 0.0), 10, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 2, 4, 1, 3],
            "{name}"
        );
        // k = 0.
        index.knn(&p(0.1, 0.0, 0.0), 0, &mut out);
        assert!(out.is_empty(), "{name}");
        // Radius 0 finds the exact duplicates.
        index.radius(&p(0.0, 0.0, 0.0), S::zero(), &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 2, 4],
            "{name}"
        );
        // The radius is inclusive.
        index.radius(&p(0.0, 0.0, 0.0), S::one(), &mut out);
        assert_eq!(out.len(), 5, "{name}");
        // Ties at the k-th distance go to the smaller index.
        index.knn(&p(0.0, 0.0, 0.0), 2, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 2],
            "{name}"
        );
        index.knn(&p(0.5, 0.5, 0.0), 4, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 1, 2, 3],
            "{name}"
        );
        // Invalid queries give nothing.
        for bad in [
            S::of_f64(-1.0),
            S::of_f64(f64::NAN),
            S::of_f64(f64::INFINITY),
        ] {
            index.radius(&p(0.0, 0.0, 0.0), bad, &mut out);
            assert!(out.is_empty(), "{name} radius {bad}");
        }
        for q in [p::<S>(f64::NAN, 0.0, 0.0), p(0.0, f64::INFINITY, 0.0)] {
            index.radius(&q, S::one(), &mut out);
            assert!(out.is_empty(), "{name}");
            index.knn(&q, 3, &mut out);
            assert!(out.is_empty(), "{name}");
        }
        // A query far away still finds its nearest.
        index.knn(&p(1e4, -3e4, 2e4), 1, &mut out);
        assert_eq!(out.len(), 1, "{name}");
    }
}

#[test]
fn spatial_edge_cases_f64() {
    edge_cases::<f64>();
}

#[test]
fn spatial_edge_cases_f32() {
    edge_cases::<f32>();
}

#[test]
fn spatial_non_finite_points_are_skipped() {
    let pts = vec![
        p::<f64>(0.0, 0.0, 0.0),
        p(f64::NAN, 0.0, 0.0),
        p(f64::INFINITY, 0.0, 0.0),
        p(0.5, 0.0, 0.0),
    ];
    let mut out = Vec::new();
    for (name, index) in all(&pts, 0.5) {
        if name == "dynamic" {
            continue; // built from the finite points: its ids differ
        }
        assert_eq!(index.len(), 2, "{name}");
        // A radius whose square overflows accepts every finite point, and nothing else.
        index.radius(&p(0.0, 0.0, 0.0), 1e300, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 3],
            "{name}"
        );
        index.knn(&p(0.0, 0.0, 0.0), 4, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 3],
            "{name}"
        );
    }
    let mut dynamic = DynamicIndex::new(0.5).unwrap();
    assert!(matches!(
        dynamic.insert(p(f64::NAN, 0.0, 0.0)),
        Err(CoreError::NonFinite { index: 0, .. })
    ));
    assert!(dynamic.is_empty());
    assert_eq!(dynamic.id_bound(), 0);
    assert!(DynamicIndex::from_points(&pts, 0.5).is_err());
}

#[test]
fn spatial_huge_coordinates() {
    // Squared distances overflow f64: they are +inf, sort last, and still come back.
    let pts = vec![
        p::<f64>(1e200, 0.0, 0.0),
        p(-1e200, 0.0, 0.0),
        p(1.0, 0.0, 0.0),
    ];
    let mut want = Vec::new();
    let mut got = Vec::new();
    let brute = BruteForce::new(&pts);
    brute.knn(&p(0.0, 0.0, 0.0), 3, &mut want);
    assert_eq!(want.iter().map(|n| n.index).collect::<Vec<_>>(), [2, 0, 1]);
    assert!(want[1].dist2.is_infinite());
    for (name, index) in all(&pts, 1e190) {
        index.knn(&p(0.0, 0.0, 0.0), 3, &mut got);
        assert_eq!(bits(&got), bits(&want), "{name}");
        index.radius(&p(0.0, 0.0, 0.0), 1e160, &mut got);
        assert_eq!(got.len(), 3, "{name}");
        index.radius(&p(0.0, 0.0, 0.0), 1e100, &mut got);
        assert_eq!(got.len(), 1, "{name}");
    }
    // f32: coordinates near f32::MAX, differences overflow.
    let pts = vec![
        p::<f32>(3e38, 0.0, 0.0),
        p(-3e38, 0.0, 0.0),
        p(0.0, 1.0, 0.0),
    ];
    let brute = BruteForce::new(&pts);
    let mut want = Vec::new();
    let mut got = Vec::new();
    for q in [
        p::<f32>(-3e38, 0.0, 0.0),
        p(3e38, 1.0, 0.0),
        p(0.0, 0.0, 0.0),
    ] {
        brute.knn(&q, 3, &mut want);
        for (name, index) in all(&pts, 1e37) {
            index.knn(&q, 3, &mut got);
            assert_eq!(bits(&got), bits(&want), "{name}");
            index.knn(&q, 2, &mut got);
            assert_eq!(bits(&got), bits(&want[..2]), "{name}");
        }
    }
}

#[test]
fn spatial_tiny_cells_error_or_stay_small() {
    let pts: Vec<Point3<f64>> = (0..1000)
        .map(|i| {
            let f = i as f64;
            p(
                (f * 0.618).fract(),
                (f * 0.414).fract(),
                (f * 0.732).fract(),
            )
        })
        .collect();
    // Cells of 1e-30 over the unit cube: coordinates beyond 2^52 cells are an error.
    assert!(matches!(
        UniformGrid::new(&pts, 1e-30),
        Err(CoreError::InvalidParameter { .. })
    ));
    let mut dynamic = DynamicIndex::new(1e-30).unwrap();
    assert!(dynamic.insert(p(0.5, 0.5, 0.5)).is_err());
    assert!(dynamic.insert(p(0.0, 0.0, 0.0)).is_ok());
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-320] {
        assert!(UniformGrid::new(&pts, bad).is_err(), "{bad}");
        assert!(DynamicIndex::<f64>::new(bad).is_err(), "{bad}");
    }
    // Cells of 1e-15 do fit: one entry per occupied cell, and queries spanning 1e14 cells
    // per axis fall back to a scan instead of visiting the cells.
    let grid = UniformGrid::new(&pts, 1e-15).unwrap();
    assert!(grid.occupied_cells() <= pts.len());
    let dynamic = DynamicIndex::from_points(&pts, 1e-15).unwrap();
    assert_eq!(dynamic.occupied_cells(), grid.occupied_cells());
    let brute = BruteForce::new(&pts);
    let (mut want, mut got) = (Vec::new(), Vec::new());
    let q = p(0.3, 0.6, 0.2);
    brute.radius(&q, 0.2, &mut want);
    assert!(!want.is_empty());
    for index in [&grid as &dyn SpatialIndex<f64>, &dynamic] {
        index.radius(&q, 0.2, &mut got);
        assert_eq!(bits(&got), bits(&want));
    }
    brute.knn(&q, 7, &mut want);
    for index in [&grid as &dyn SpatialIndex<f64>, &dynamic] {
        index.knn(&q, 7, &mut got);
        assert_eq!(bits(&got), bits(&want));
    }
}

#[test]
fn spatial_many_duplicates() {
    let mut pts = vec![p::<f32>(0.25, 0.5, 0.75); 2000];
    pts.push(p(0.3, 0.5, 0.75));
    let mut out = Vec::new();
    for (name, index) in all(&pts, 0.1) {
        index.knn(&p(0.26, 0.5, 0.75), 5, &mut out);
        assert_eq!(
            out.iter().map(|n| n.index).collect::<Vec<_>>(),
            [0, 1, 2, 3, 4],
            "{name}"
        );
        index.radius(&p(0.25, 0.5, 0.75), 0.0, &mut out);
        assert_eq!(out.len(), 2000, "{name}");
    }
}

#[test]
fn spatial_dynamic_ids_are_stable() {
    let mut index = DynamicIndex::<f64>::new(0.25).unwrap();
    let ids: Vec<usize> = (0..10)
        .map(|i| index.insert(p(i as f64 * 0.1, 0.0, 0.0)).unwrap())
        .collect();
    assert_eq!(ids, (0..10).collect::<Vec<_>>());
    assert!(index.remove(3));
    assert!(!index.remove(3));
    assert!(!index.remove(42));
    assert_eq!(index.len(), 9);
    assert_eq!(index.position(3), None);
    assert_eq!(index.position(4), Some(p(0.4, 0.0, 0.0)));
    assert!(index.contains(4) && !index.contains(3));
    // A new point gets a new id; removed ids are not reused.
    assert_eq!(index.insert(p(0.3, 0.0, 0.0)).unwrap(), 10);
    assert_eq!(index.id_bound(), 11);
    assert_eq!(
        index.iter().map(|(id, _)| id).collect::<Vec<_>>(),
        [0, 1, 2, 4, 5, 6, 7, 8, 9, 10]
    );
    let mut out = Vec::new();
    index.radius(&p(0.3, 0.0, 0.0), 0.05, &mut out);
    assert_eq!(out.iter().map(|n| n.index).collect::<Vec<_>>(), [10]);
    // Emptied cells are dropped.
    for id in index.iter().map(|(id, _)| id).collect::<Vec<_>>() {
        assert!(index.remove(id));
    }
    assert!(index.is_empty());
    assert_eq!(index.occupied_cells(), 0);
    index.knn(&p(0.0, 0.0, 0.0), 3, &mut out);
    assert!(out.is_empty());
}

/// The grid cursor's sort on the shapes that take each of its branches: hundreds of
/// candidates a block (several masks of 64), a sampled surface (one neighbour a bucket, the
/// insertion pass), 2000 duplicates (one bucket past the insertion pass's limit, the
/// comparison sort) and radius 0 (no buckets at all); neighbours and positions as the brute
/// force's, to the bit, through the visit and the bulk view.
#[test]
fn spatial_grid_cursor_sort_branches() {
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts: Vec<Point3<f64>> = (0..3000)
        .map(|_| {
            let (u, v) = (next(), next());
            p(u, v, 0.2 * (6.0 * u).sin() * v)
        })
        .collect();
    pts.extend(std::iter::repeat_n(p(0.5, 0.5, 2.0), 2000));
    let brute = BruteForce::new(&pts);
    let (mut want, mut got) = (Vec::new(), Vec::new());
    for (radius, cell) in [(0.05, 0.05), (0.08, 0.05), (0.0, 0.05), (0.3, 0.05)] {
        let grid = UniformGrid::new(&pts, cell).unwrap();
        let mut cursor = grid.cursor();
        let queries = (0..200).map(|k| {
            let q = pts[(k * 37) % pts.len()];
            p(q.x + 0.01 * next(), q.y, q.z)
        });
        for q in queries.chain([p(0.5, 0.5, 2.0), p(0.5, 0.5, 2.01)]) {
            brute.radius(&q, radius, &mut want);
            let mut positions = Vec::new();
            got.clear();
            cursor.radius_with(&q, radius, |n, at| {
                got.push(n);
                positions.push(at);
            });
            assert_eq!(bits(&got), bits(&want), "radius {radius} at {q:?}");
            for (n, at) in got.iter().zip(&positions) {
                assert_eq!(pts[n.index], *at);
            }
            // The bulk view of the same query: the same neighbours, in the same order.
            let view = cursor.radius_view(&q, radius);
            assert_eq!(view.len(), want.len());
            assert!(view.indices().eq(want.iter().map(|n| n.index)));
            assert!(view.positions().eq(want.iter().map(|n| pts[n.index])));
            // In cell order: the same neighbours, sorted by the grid's CellOrder key.
            let order = CellOrder::new(cell).unwrap();
            let mut keyed: Vec<_> = want
                .iter()
                .map(|n| order.key(&pts[n.index], n.index))
                .collect();
            keyed.sort_unstable();
            let view = cursor.radius_view_in_cell_order(&q, radius);
            assert!(view.indices().eq(keyed.iter().map(|&(_, i)| i)));
            assert!(view.positions().eq(keyed.iter().map(|&(_, i)| pts[i])));
        }
    }
}
