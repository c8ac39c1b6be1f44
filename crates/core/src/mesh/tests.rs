//! Tests of the half-edge mesh, each run in f32 and f64.

use std::collections::{HashSet, VecDeque};
use std::f64::consts::PI;

use proptest::prelude::*;

use super::*;
use crate::{Point3, Polygons, Real, Vector3};

/// Runs a generic test in both precisions.
macro_rules! both {
    ($name:ident) => {
        mod $name {
            #[test]
            fn f32() {
                super::$name::<f32>();
            }
            #[test]
            fn f64() {
                super::$name::<f64>();
            }
        }
    };
}

fn points<S: Real>(p: &[[f64; 3]]) -> Vec<Point3<S>> {
    p.iter()
        .map(|p| Point3::new(S::of_f64(p[0]), S::of_f64(p[1]), S::of_f64(p[2])))
        .collect()
}

fn polygons(faces: &[&[u32]]) -> Polygons {
    let mut p = Polygons::new();
    faces.iter().for_each(|f| p.push(f));
    p
}

fn tetrahedron<S: Real>() -> HalfEdgeMesh<S> {
    let p = points(&[[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]]);
    HalfEdgeMesh::from_triangles(p, &[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]).unwrap()
}

/// The unit cube as six outward quads; vertex `x + 2y + 4z`.
fn cube<S: Real>() -> (Vec<Point3<S>>, Polygons) {
    let p: Vec<[f64; 3]> = (0..8)
        .map(|v| [(v & 1) as f64, ((v >> 1) & 1) as f64, ((v >> 2) & 1) as f64])
        .collect();
    let quads: [&[u32]; 6] = [
        &[0, 2, 3, 1],
        &[4, 5, 7, 6],
        &[0, 1, 5, 4],
        &[2, 6, 7, 3],
        &[0, 4, 6, 2],
        &[1, 3, 7, 5],
    ];
    (points(&p), polygons(&quads))
}

/// `nx` by `ny` unit cells in the plane z = 0, each split along its (i, j)–(i+1, j+1)
/// diagonal, counter-clockwise seen from +z; vertex `(i, j)` is `j (nx + 1) + i`.
fn grid_triangles(nx: u32, ny: u32) -> Vec<[u32; 3]> {
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    t
}

fn grid_points<S: Real>(nx: u32, ny: u32) -> Vec<Point3<S>> {
    let mut p = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            p.push([i as f64, j as f64, 0.0]);
        }
    }
    points(&p)
}

fn grid<S: Real>(nx: u32, ny: u32) -> HalfEdgeMesh<S> {
    HalfEdgeMesh::from_triangles(grid_points(nx, ny), &grid_triangles(nx, ny)).unwrap()
}

/// A torus of radii `big` and `small`, `nu` by `nv` outward quads.
fn torus<S: Real>(big: f64, small: f64, nu: u32, nv: u32) -> (Vec<Point3<S>>, Polygons) {
    let mut p = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (
                2.0 * PI * i as f64 / nu as f64,
                2.0 * PI * j as f64 / nv as f64,
            );
            let rho = big + small * v.cos();
            p.push([rho * u.cos(), rho * u.sin(), small * v.sin()]);
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + j % nv;
    let mut quads = Polygons::new();
    for i in 0..nu {
        for j in 0..nv {
            quads.push(&[id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (points(&p), quads)
}

/// A unit UV sphere: two poles and `rings` latitude rings of `sectors` vertices; quads
/// between rings, triangles at the poles.
fn uv_sphere<S: Real>(rings: u32, sectors: u32) -> HalfEdgeMesh<S> {
    let mut p = vec![[0.0, 0.0, 1.0]];
    for r in 0..rings {
        let theta = PI * (r + 1) as f64 / (rings + 1) as f64;
        for s in 0..sectors {
            let phi = 2.0 * PI * s as f64 / sectors as f64;
            p.push([
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ]);
        }
    }
    p.push([0.0, 0.0, -1.0]);
    let south = p.len() as u32 - 1;
    let id = |r: u32, s: u32| 1 + r * sectors + s % sectors;
    let mut faces = Polygons::new();
    for s in 0..sectors {
        faces.push(&[0, id(0, s), id(0, s + 1)]);
        for r in 0..rings - 1 {
            faces.push(&[id(r, s), id(r + 1, s), id(r + 1, s + 1), id(r, s + 1)]);
        }
        faces.push(&[id(rings - 1, s), south, id(rings - 1, s + 1)]);
    }
    HalfEdgeMesh::from_polygons(points(&p), &faces).unwrap()
}

fn close<S: Real>(a: S, b: f64, tolerance: f64) -> bool {
    (a.as_f64() - b).abs() <= tolerance
}

/// Every local invariant of the half-edge structure.
fn check_structure<S: Real>(m: &HalfEdgeMesh<S>) {
    for h in m.half_edges() {
        assert_eq!(m.twin(m.twin(h)), h);
        assert_ne!(m.twin(h), h);
        assert_eq!(m.next(m.prev(h)), h);
        assert_eq!(m.prev(m.next(h)), h);
        assert_eq!(m.origin(m.next(h)), m.target(h));
        assert_eq!(m.origin(m.twin(h)), m.target(h));
        assert!(m.face(h).is_some() || m.face(m.twin(h)).is_some());
        assert_eq!(m.face(m.next(h)), m.face(h));
        if m.face(h).is_some() {
            assert_eq!(m.next(m.next(m.next(h))), h, "face loop of {h} closes");
        } else {
            let mut g = m.next(h);
            let mut steps = 1;
            while g != h {
                assert!(m.is_boundary_half_edge(g));
                g = m.next(g);
                steps += 1;
                assert!(steps <= m.half_edge_count(), "boundary loop of {h} closes");
            }
        }
    }
    let mut valences = 0;
    for v in m.vertices() {
        valences += m.valence(v);
        for h in m.outgoing(v) {
            assert_eq!(m.origin(h), v);
        }
        assert_eq!(m.is_isolated(v), m.valence(v) == 0);
    }
    assert_eq!(valences, 2 * m.edge_count());
}

fn closed_solids<S: Real>() {
    let eps = 10.0 * S::EPSILON.as_f64();
    let t = tetrahedron::<S>();
    check_structure(&t);
    assert!(t.is_closed());
    assert_eq!(
        (t.vertex_count(), t.edge_count(), t.face_count()),
        (4, 6, 4)
    );
    assert_eq!(t.euler_characteristic(), 2);
    assert_eq!(t.genus(), Some(0));
    assert!(t.boundary_loops().is_empty());
    assert!(
        close(t.signed_volume(), 1.0 / 6.0, eps),
        "{}",
        t.signed_volume()
    );
    assert!(
        t.vertices()
            .all(|v| t.valence(v) == 3 && !t.is_boundary_vertex(v))
    );

    let (p, quads) = cube::<S>();
    let c = HalfEdgeMesh::from_polygons(p, &quads).unwrap();
    check_structure(&c);
    assert!(c.is_closed());
    assert_eq!(
        (c.vertex_count(), c.edge_count(), c.face_count()),
        (8, 18, 12)
    );
    assert_eq!(c.euler_characteristic(), 2);
    assert_eq!(c.genus(), Some(0));
    assert_eq!(c.connected_components().count, 1);
    assert!(close(c.signed_volume(), 1.0, eps), "{}", c.signed_volume());
    assert!(close(c.area(), 6.0, eps));
    // Each quad became two triangles with its outward normal.
    for f in c.faces() {
        let quad = c.source_polygon(f);
        assert_eq!(quad, f.index() / 2);
        let centre =
            c.face_centroid(f) - Point3::new(S::of_f64(0.5), S::of_f64(0.5), S::of_f64(0.5));
        let n = c.face_normal(f);
        assert!(close(n.dot(&centre), 0.5, eps), "face {f} points outwards");
    }
    // Vertex normals of a corner point into its octant.
    for v in c.vertices() {
        let n = c.vertex_normal(v);
        let outward = c.position(v) - Point3::new(S::of_f64(0.5), S::of_f64(0.5), S::of_f64(0.5));
        assert!((0..3).all(|i| n[i] * outward[i] > S::zero()));
        assert!(close(n.norm(), 1.0, eps));
    }
    assert!(close(
        c.mean_edge_length(),
        (12.0 + 6.0 * 2f64.sqrt()) / 18.0,
        eps
    ));
}
both!(closed_solids);

/// The volume of the inscribed polyhedral torus converges to 2π²Rr² with error O(h²): a
/// circle of n chords encloses sin(2π/n)/(2π/n) ≈ 1 − (2π/n)²/6 of the disc's area, and the
/// torus loses about that fraction in each direction. For nu = 64, nv = 32 the estimate is
/// 0.16 % + 0.64 % = 0.8 %; we allow 1 %, and check that doubling both resolutions divides
/// the error by about four.
fn torus_topology_and_volume<S: Real>() {
    let (big, small) = (1.0, 0.3);
    let exact = 2.0 * PI * PI * big * small * small;
    let error = |nu, nv| {
        let (p, quads) = torus::<S>(big, small, nu, nv);
        let m = HalfEdgeMesh::from_polygons(p, &quads).unwrap();
        check_structure(&m);
        assert!(m.is_closed());
        assert_eq!(m.euler_characteristic(), 0);
        assert_eq!(m.genus(), Some(1));
        assert!(m.vertices().all(|v| m.valence(v) == 6));
        (exact - m.signed_volume().as_f64()) / exact
    };
    let coarse = error(64, 32);
    assert!(coarse > 0.0 && coarse < 0.01, "relative error {coarse}");
    let fine = error(128, 64);
    let ratio = fine / coarse;
    println!("{}: torus volume error {coarse:.5} -> {fine:.5}", S::NAME);
    assert!((0.2..0.3).contains(&ratio), "error ratio {ratio}");
}
both!(torus_topology_and_volume);

fn open_grid<S: Real>() {
    let (nx, ny) = (5u32, 3u32);
    let m = grid::<S>(nx, ny);
    check_structure(&m);
    let id = |i: u32, j: u32| VertexId(j * (nx + 1) + i);
    let on_boundary = |i: u32, j: u32| i == 0 || j == 0 || i == nx || j == ny;
    assert!(!m.is_closed());
    assert_eq!(m.euler_characteristic(), 1);
    assert_eq!(m.genus(), Some(0));
    for j in 0..=ny {
        for i in 0..=nx {
            let v = id(i, j);
            assert_eq!(m.is_boundary_vertex(v), on_boundary(i, j));
            let expected = match (i, j) {
                (0, 0) => 3,
                (i, j) if i == nx && j == ny => 3,
                (i, 0) if i == nx => 2,
                (0, j) if j == ny => 2,
                (i, j) if on_boundary(i, j) => 4,
                _ => 6,
            };
            assert_eq!(m.valence(v), expected, "valence of ({i}, {j})");
            // Neighbours turn counter-clockwise about +z; on the boundary they run from one
            // boundary neighbour to the other; face k lies between neighbours k and k + 1.
            let p = m.position(v);
            let ring: Vec<VertexId> = m.neighbours(v).collect();
            let faces: Vec<FaceId> = m.vertex_faces(v).collect();
            let boundary = m.is_boundary_vertex(v);
            assert_eq!(
                faces.len(),
                if boundary { ring.len() - 1 } else { ring.len() }
            );
            for k in 0..faces.len() {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                let turn = (m.position(a) - p).cross(&(m.position(b) - p));
                assert!(turn.z > S::zero(), "ccw at ({i}, {j})");
                let corners = m.face_vertices(faces[k]);
                assert!([v, a, b].iter().all(|x| corners.contains(x)));
            }
            if boundary {
                assert!(m.is_boundary_vertex(ring[0]));
                assert!(m.is_boundary_vertex(*ring.last().unwrap()));
                let first = m.find_half_edge(v, ring[0]).unwrap();
                assert!(m.is_boundary_edge(first) && !m.is_boundary_half_edge(first));
                assert!(m.is_boundary_half_edge(m.outgoing_half_edge(v).unwrap()));
            }
        }
    }
    let boundary_edges = m
        .half_edges()
        .filter(|&h| m.is_boundary_half_edge(h))
        .count();
    assert_eq!(boundary_edges, (2 * (nx + ny)) as usize);
    let loops = m.boundary_loops();
    assert_eq!(loops.len(), 1);
    let cycle = &loops[0];
    assert_eq!(cycle.len(), (2 * (nx + ny)) as usize);
    assert_eq!(cycle.iter().collect::<HashSet<_>>().len(), cycle.len());
    let mut twice_area = 0.0;
    for k in 0..cycle.len() {
        let (a, b) = (
            m.position(cycle[k]),
            m.position(cycle[(k + 1) % cycle.len()]),
        );
        assert!(
            close((b - a).norm(), 1.0, 0.0),
            "consecutive boundary vertices"
        );
        twice_area += a.x.as_f64() * b.y.as_f64() - b.x.as_f64() * a.y.as_f64();
    }
    assert_eq!(
        twice_area,
        -2.0 * (nx * ny) as f64,
        "clockwise seen from +z"
    );
    assert!(m.vertices().all(|v| m.vertex_normal(v) == Vector3::z()));
}
both!(open_grid);

/// The largest angle between a vertex normal and the radial direction on a UV sphere is
/// first order in the angular step h = π / (rings + 1), since the triangulated rings are not
/// symmetric about the vertex; we allow h / 4 and check that it halves with the step.
fn sphere_normals_are_radial<S: Real>() {
    let worst = |rings: u32| {
        let m = uv_sphere::<S>(rings, 2 * (rings + 1));
        check_structure(&m);
        assert_eq!(m.genus(), Some(0));
        m.vertices()
            .map(|v| {
                let n = m.vertex_normal(v);
                let r = m.position(v).coords.normalize();
                n.dot(&r).as_f64().min(1.0).acos()
            })
            .fold(0.0, f64::max)
    };
    let (coarse, fine) = (worst(15), worst(31));
    let step = PI / 16.0;
    assert!(fine > 0.4 * coarse, "first order: {fine} vs {coarse}");
    println!(
        "{}: worst normal angle {coarse:.5} -> {fine:.5} rad",
        S::NAME
    );
    assert!(coarse < step / 4.0, "worst angle {coarse} rad, step {step}");
    assert!(fine < coarse * 0.75, "{fine} vs {coarse}");
}
both!(sphere_normals_are_radial);

fn k_rings_on_a_grid<S: Real>() {
    let n = 20;
    let m = grid::<S>(n, n);
    let v = VertexId(10 * (n + 1) + 10);
    let mut buffer = Neighbourhood::new();
    for k in 0..=4 {
        m.k_ring(v, k, &mut buffer);
        // Hexagonal numbers: the regular triangulation is a triangular lattice.
        assert_eq!(buffer.len(), 3 * k * (k + 1) + 1, "k = {k}");
        assert_eq!(buffer.faces().len(), 6 * k * k, "k = {k}");
        assert_eq!(buffer.ring_count(), k + 1);
        for r in 0..=k {
            assert_eq!(buffer.ring(r).len(), if r == 0 { 1 } else { 6 * r });
        }
        assert!(buffer.ring(k + 1).is_empty());
        assert_eq!(buffer.vertices()[0], v);
        assert!(buffer.distances_squared().is_empty());
    }
    m.k_ring(v, 1, &mut buffer);
    assert_eq!(buffer.ring(1), m.neighbours(v).collect::<Vec<_>>());
    assert_eq!(buffer.faces(), m.vertex_faces(v).collect::<Vec<_>>());
    // A corner: rings are clipped by the boundary, and the search stops on a small mesh.
    let small = grid::<S>(2, 2);
    small.k_ring(VertexId(0), 10, &mut buffer);
    assert_eq!(buffer.len(), 9);
    assert_eq!(buffer.faces().len(), 8);
    assert_eq!(buffer.ring_count(), 3);
}
both!(k_rings_on_a_grid);

/// A grid folded into a narrow V along its middle column, so that the two sheets come
/// within a ball that the mesh only connects around the fold.
fn folded_grid<S: Real>(n: u32) -> HalfEdgeMesh<S> {
    let alpha = 10f64.to_radians();
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let u = i as f64 - (n / 2) as f64;
            p.push([u.abs() * alpha.cos(), j as f64, u * alpha.sin()]);
        }
    }
    HalfEdgeMesh::from_triangles(points(&p), &grid_triangles(n, n)).unwrap()
}

/// The vertices within `radius` of `v` that a path of such vertices joins to `v`, found
/// without the mesh's search: filter by distance, then flood through edges.
fn brute_radius<S: Real>(m: &HalfEdgeMesh<S>, v: VertexId, radius: f64) -> HashSet<VertexId> {
    let centre = m.position(v);
    let inside: HashSet<VertexId> = m
        .vertices()
        .filter(|&w| (m.position(w) - centre).norm().as_f64() <= radius)
        .collect();
    let mut reached = HashSet::from([v]);
    let mut queue = VecDeque::from([v]);
    while let Some(u) = queue.pop_front() {
        for w in m.neighbours(u) {
            if inside.contains(&w) && reached.insert(w) {
                queue.push_back(w);
            }
        }
    }
    reached
}

fn radius_matches_brute_force<S: Real>() {
    let m = folded_grid::<S>(16);
    let mut buffer = Neighbourhood::new();
    let mut cut_off = 0;
    for (k, v) in m.vertices().enumerate().step_by(7) {
        let radius = 1.05 + (k % 5) as f64 * 0.9;
        m.radius_neighbourhood(v, S::of_f64(radius), &mut buffer);
        let found: HashSet<VertexId> = buffer.vertices().iter().copied().collect();
        assert_eq!(found.len(), buffer.len(), "no duplicates");
        assert_eq!(
            found,
            brute_radius(&m, v, radius),
            "vertex {v}, radius {radius}"
        );
        assert_eq!(buffer.vertices()[0], v);
        for (w, d2) in buffer.vertices().iter().zip(buffer.distances_squared()) {
            assert_eq!(*d2, (m.position(*w) - m.position(v)).norm_squared());
        }
        let ball = m
            .vertices()
            .filter(|&w| (m.position(w) - m.position(v)).norm().as_f64() <= radius)
            .count();
        cut_off += ball - found.len();
    }
    assert!(
        cut_off > 0,
        "the fold must hide some vertices inside the ball"
    );
    m.radius_neighbourhood(VertexId(0), S::of_f64(-1.0), &mut buffer);
    assert_eq!(buffer.vertices(), &[VertexId(0)]);
    // The buffer adapts to a smaller mesh.
    let t = tetrahedron::<S>();
    t.radius_neighbourhood(VertexId(0), S::of_f64(1.0), &mut buffer);
    assert_eq!(buffer.len(), 4);
    assert_eq!(buffer.ring_count(), 2);
}
both!(radius_matches_brute_force);

fn non_manifold_edge<S: Real>() {
    let p = points::<S>(&[
        [0., 0., 0.],
        [1., 0., 0.],
        [0., 1., 0.],
        [0., -1., 0.],
        [0., 0., 1.],
    ]);
    let faces = Polygons::from_triangles(&[[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    let expected = MeshError::NonManifoldEdge {
        a: 0,
        b: 1,
        faces: vec![0, 1, 2],
    };
    assert_eq!(
        expected.to_string(),
        "edge (0, 1) is shared by 3 faces (0, 1, 2)"
    );
    assert_eq!(
        HalfEdgeMesh::from_polygons(p.clone(), &faces),
        Err(expected.clone())
    );
    let report = diagnose(5, &faces);
    assert_eq!(report.problems, vec![expected]);
    assert!(!report.is_manifold());
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &faces).unwrap();
    check_structure(&m);
    assert_eq!(repair.detached_faces, vec![2]);
    assert_eq!(m.vertex_count(), 7);
    assert_eq!(
        (
            repair.original_of(VertexId(5)),
            repair.original_of(VertexId(6))
        ),
        (0, 1)
    );
    assert_eq!(m.connected_components().count, 2);
    assert_eq!(m.isolated_vertex_count(), 0);
}
both!(non_manifold_edge);

fn bow_tie_vertex<S: Real>() {
    let p = points::<S>(&[
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [-1., 0., 0.],
        [-1., -1., 0.],
    ]);
    let faces = Polygons::from_triangles(&[[0, 1, 2], [0, 3, 4]]);
    let expected = MeshError::NonManifoldVertex { vertex: 0, fans: 2 };
    assert_eq!(
        HalfEdgeMesh::from_polygons(p.clone(), &faces),
        Err(expected.clone())
    );
    assert_eq!(diagnose(5, &faces).problems, vec![expected]);
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &faces).unwrap();
    check_structure(&m);
    assert_eq!(m.vertex_count(), 6);
    assert_eq!(repair.split_vertices, vec![(0, 2)]);
    assert_eq!(repair.original_of(VertexId(5)), 0);
    assert_eq!(m.position(VertexId(5)), m.position(VertexId(0)));
    assert_eq!(m.face_vertices(FaceId(1))[0], VertexId(5));
    assert!(diagnose(m.vertex_count(), &Polygons::from_triangles(&faces_of(&m))).is_manifold());
    assert_eq!(m.boundary_loop_count(), 2);
    assert_eq!(m.genus(), Some(0));
    // Closed fans touching at a vertex: two tetrahedra sharing vertex 0.
    let two = Polygons::from_triangles(&[
        [0, 2, 1],
        [0, 1, 3],
        [0, 3, 2],
        [1, 2, 3],
        [0, 5, 4],
        [0, 4, 6],
        [0, 6, 5],
        [4, 5, 6],
    ]);
    assert_eq!(
        diagnose(7, &two).problems,
        vec![MeshError::NonManifoldVertex { vertex: 0, fans: 2 }]
    );
}
both!(bow_tie_vertex);

fn faces_of<S: Real>(m: &HalfEdgeMesh<S>) -> Vec<[u32; 3]> {
    m.faces().map(|f| m.face_vertices(f).map(|v| v.0)).collect()
}

fn inconsistent_orientation<S: Real>() {
    let p = points::<S>(&[[0., 0., 0.], [1., 0., 0.], [0.5, 1., 0.], [0.5, -1., 0.]]);
    let faces = Polygons::from_triangles(&[[0, 1, 2], [0, 1, 3]]);
    let expected = MeshError::InconsistentOrientation {
        a: 0,
        b: 1,
        faces: [0, 1],
    };
    assert_eq!(
        expected.to_string(),
        "edge (0, 1) is used in the same direction by faces 0 and 1 (inconsistent orientation)"
    );
    assert_eq!(
        HalfEdgeMesh::from_polygons(p.clone(), &faces),
        Err(expected)
    );
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &faces).unwrap();
    assert_eq!(repair.flipped_faces, vec![1]);
    assert!(repair.detached_faces.is_empty() && repair.added_vertex_count() == 0);
    assert!(m.faces().all(|f| m.face_normal(f) == Vector3::z()));

    // A grid with a block of flipped faces: the block (the minority) is flipped back.
    let mut t = grid_triangles(6, 6);
    for tri in &mut t[10..16] {
        tri.swap(1, 2);
    }
    let polys = Polygons::from_triangles(&t);
    assert!(!diagnose(49, &polys).is_manifold());
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(grid_points::<S>(6, 6), &polys).unwrap();
    assert_eq!(repair.flipped_faces, (10..16).collect::<Vec<_>>());
    assert!(m.faces().all(|f| m.face_normal(f) == Vector3::z()));
    assert_eq!(m.boundary_loop_count(), 1);
}
both!(inconsistent_orientation);

fn mobius_strip_is_detached<S: Real>() {
    // A strip of 12 quads whose ends are glued with a half twist.
    let n = 12u32;
    let mut p = Vec::new();
    for i in 0..n {
        let u = 2.0 * PI * i as f64 / n as f64;
        for s in [-0.3, 0.3] {
            let rho = 1.0 + s * (u / 2.0).cos();
            p.push([rho * u.cos(), rho * u.sin(), s * (u / 2.0).sin()]);
        }
    }
    let mut faces = Polygons::new();
    for i in 0..n {
        let (a, b) = (2 * i, 2 * i + 1);
        let (c, d) = if i + 1 < n {
            (2 * i + 2, 2 * i + 3)
        } else {
            (1, 0)
        };
        faces.push(&[a, c, d, b]);
    }
    let p = points::<S>(&p);
    let report = diagnose(p.len(), &faces);
    assert!(matches!(
        report.problems[..],
        [MeshError::InconsistentOrientation { .. }]
    ));
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &faces).unwrap();
    check_structure(&m);
    assert_eq!(repair.detached_faces.len(), 1);
    assert!(!repair.is_unchanged());
    assert_eq!(m.vertex_count(), (2 * n + 2) as usize);
    assert_eq!(m.boundary_loop_count(), 1);
    assert_eq!(m.genus(), Some(0));
}
both!(mobius_strip_is_detached);

fn bad_indices_and_degenerate_faces<S: Real>() {
    let p = points::<S>(&[
        [0., 0., 0.],
        [1., 0., 0.],
        [0., 1., 0.],
        [1., 1., 0.],
        [5., 5., 5.],
    ]);
    let faces = polygons(&[&[0, 1, 2], &[2, 1, 7], &[0, 1], &[1, 3, 3], &[1, 3, 2]]);
    let out_of_range = MeshError::IndexOutOfRange {
        face: 1,
        corner: 2,
        index: 7,
        vertex_count: 5,
    };
    assert_eq!(
        out_of_range.to_string(),
        "face 1 corner 2: vertex index 7 is out of range (5 vertices)"
    );
    assert_eq!(
        HalfEdgeMesh::from_polygons(p.clone(), &faces),
        Err(out_of_range.clone())
    );
    assert_eq!(
        HalfEdgeMesh::from_polygons_repaired(p.clone(), &faces),
        Err(out_of_range.clone())
    );
    let report = diagnose(5, &faces);
    assert_eq!(
        report.problems,
        vec![
            out_of_range,
            MeshError::TooFewCorners {
                face: 2,
                corners: 2
            },
            MeshError::RepeatedVertex { face: 3, vertex: 3 },
        ]
    );
    assert_eq!(report.isolated_vertices, 1);
    assert!(report.to_string().contains("face 2 has 2 corners"));
    // Without the bad index, repair drops the degenerate faces and keeps the rest.
    let faces = polygons(&[&[0, 1, 2], &[0, 1], &[1, 3, 3], &[1, 3, 2]]);
    let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &faces).unwrap();
    assert_eq!(
        repair.dropped_faces.iter().map(|d| d.0).collect::<Vec<_>>(),
        vec![1, 2]
    );
    assert_eq!(m.face_count(), 2);
    assert_eq!(m.source_polygon(FaceId(1)), 3);
    assert_eq!(m.isolated_vertex_count(), 1);
    assert!(!m.is_boundary_vertex(VertexId(4)) && m.is_isolated(VertexId(4)));
    assert_eq!(m.euler_characteristic(), 1);
    assert_eq!(m.genus(), Some(0));
    let mut m = m;
    assert_eq!(
        m.set_positions(vec![Point3::origin(); 2]),
        Err(MeshError::PositionCount {
            expected: 5,
            found: 2
        })
    );
}
both!(bad_indices_and_degenerate_faces);

/// Two quads glued along their whole boundary form a valid polygon mesh, but both fans use the
/// diagonal (0, 2): the clash is reported, not papered over.
fn triangulation_conflict<S: Real>() {
    let p = points::<S>(&[[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]]);
    let faces = polygons(&[&[0, 1, 2, 3], &[0, 3, 2, 1]]);
    assert!(diagnose(4, &faces).is_manifold());
    let error = HalfEdgeMesh::from_polygons(p, &faces).unwrap_err();
    assert!(
        matches!(error, MeshError::TriangulationConflict { a: 0, b: 2, .. }),
        "{error}"
    );
    let report = diagnose(4, &polygons(&[&[0, 1, 2], &[0, 1, 3], &[1, 0]]));
    let text = report.to_string();
    assert!(text.starts_with("4 vertices, 3 faces, 0 isolated vertices: not manifold, 2 problems"));
    assert_eq!(text.lines().count(), 3, "{text}");
}
both!(triangulation_conflict);

/// A rotation from three angles, and a translation.
fn rigid<S: Real>(angles: [f64; 3], shift: [f64; 3]) -> impl Fn(Point3<S>) -> Point3<S> {
    let r = nalgebra::Rotation3::from_euler_angles(
        S::of_f64(angles[0]),
        S::of_f64(angles[1]),
        S::of_f64(angles[2]),
    );
    let t = Vector3::new(
        S::of_f64(shift[0]),
        S::of_f64(shift[1]),
        S::of_f64(shift[2]),
    );
    move |p| r * p + t
}

fn rigid_motion<S: Real>(angles: [f64; 3], shift: [f64; 3]) {
    let (p, quads) = torus::<S>(1.0, 0.4, 24, 12);
    let m = HalfEdgeMesh::from_polygons(p.clone(), &quads).unwrap();
    let motion = rigid::<S>(angles, shift);
    let mut moved = m.clone();
    moved
        .set_positions(p.into_iter().map(&motion).collect())
        .unwrap();
    let tolerance = 200.0 * S::EPSILON.as_f64();
    let r = |n: Vector3<S>| motion(Point3::from(n)) - motion(Point3::origin());
    for v in m.vertices() {
        assert_eq!(m.valence(v), moved.valence(v));
        assert!(
            (r(m.vertex_normal(v)) - moved.vertex_normal(v))
                .norm()
                .as_f64()
                < tolerance
        );
    }
    for f in m.faces() {
        assert!((r(m.face_normal(f)) - moved.face_normal(f)).norm().as_f64() < tolerance);
    }
    let (a, b) = (m.signed_volume().as_f64(), moved.signed_volume().as_f64());
    assert!((a - b).abs() < tolerance * a.abs());
}

/// Triangles of a random subset of grid points (a triangle when all three corners are
/// chosen); repaired, since such subsets often touch at a vertex.
fn subset_mesh(nx: u32, chosen: &[bool]) -> (HalfEdgeMesh<f64>, Polygons) {
    let triangles: Vec<[u32; 3]> = grid_triangles(nx, nx)
        .into_iter()
        .filter(|t| t.iter().all(|&v| chosen[v as usize]))
        .collect();
    let polys = Polygons::from_triangles(&triangles);
    let (m, _) = HalfEdgeMesh::from_polygons_repaired(grid_points(nx, nx), &polys).unwrap();
    (m, polys)
}

proptest! {
    #[test]
    fn euler_formula_on_grid_subsets(chosen in proptest::collection::vec(any::<bool>(), 49)) {
        let (m, polys) = subset_mesh(6, &chosen);
        check_structure(&m);
        // Every component is a disc with holes: χ = Σ (2 − b_i) = 2c − b, genus 0.
        let c = m.connected_components().count as i64;
        let b = m.boundary_loop_count() as i64;
        prop_assert_eq!(m.euler_characteristic(), 2 * c - b);
        prop_assert_eq!(m.genus(), Some(0));
        let edges: HashSet<(u32, u32)> = polys
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
            .collect();
        // Splitting a bow-tie vertex adds a vertex but no edge.
        prop_assert_eq!(m.edge_count(), edges.len());
        prop_assert_eq!(m.face_count(), polys.len());
        let plain = HalfEdgeMesh::<f64>::from_polygons(grid_points(6, 6), &polys);
        prop_assert_eq!(plain.is_ok(), diagnose(49, &polys).is_manifold());
    }

    /// Repair turns any soup of triangles into a valid mesh, changing nothing when the soup
    /// was already manifold.
    #[test]
    fn repair_makes_any_triangle_soup_manifold(
        soup in proptest::collection::vec((0u32..8, 0u32..8, 0u32..8), 1..24),
    ) {
        let triangles: Vec<[u32; 3]> = soup
            .into_iter()
            .filter(|(a, b, c)| a != b && b != c && a != c)
            .map(|(a, b, c)| [a, b, c])
            .collect();
        let polys = Polygons::from_triangles(&triangles);
        let p: Vec<Point3<f64>> = (0..8).map(|k| Point3::new(k as f64, (k * k) as f64, 1.0)).collect();
        let (m, repair) = HalfEdgeMesh::from_polygons_repaired(p, &polys).unwrap();
        check_structure(&m);
        prop_assert_eq!(m.face_count(), triangles.len());
        prop_assert!(diagnose(m.vertex_count(), &Polygons::from_triangles(&faces_of(&m))).is_manifold());
        prop_assert_eq!(repair.is_unchanged(), diagnose(8, &polys).is_manifold());
        for v in m.vertices() {
            prop_assert_eq!(m.position(v), m.position(VertexId(repair.original_of(v) as u32)));
        }
        prop_assert!(m.genus().is_some());
    }

    #[test]
    fn rigid_motion_keeps_valences_and_rotates_normals(
        a in -3.0..3.0f64, b in -1.5..1.5f64, c in -3.0..3.0f64,
        x in -10.0..10.0f64, y in -10.0..10.0f64, z in -10.0..10.0f64,
    ) {
        rigid_motion::<f32>([a, b, c], [x, y, z]);
        rigid_motion::<f64>([a, b, c], [x, y, z]);
    }
}

/// Timings on a 75 000-triangle torus: `cargo test --release -p pss-core mesh::tests::timing
/// -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing() {
    use std::time::Instant;
    let (p, quads) = torus::<f64>(1.0, 0.3, 250, 150);
    let best = |f: &mut dyn FnMut()| {
        (0..5)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let quad_time = best(&mut || {
        HalfEdgeMesh::from_polygons(p.clone(), &quads).unwrap();
    });
    let m = HalfEdgeMesh::from_polygons(p.clone(), &quads).unwrap();
    let triangles = Polygons::from_triangles(&faces_of(&m));
    let tri_time = best(&mut || {
        HalfEdgeMesh::from_polygons(p.clone(), &triangles).unwrap();
    });
    let report_time = best(&mut || {
        diagnose(p.len(), &triangles);
    });
    println!(
        "{} faces: from quads {:.1} ms, from triangles {:.1} ms, diagnose {:.1} ms",
        m.face_count(),
        quad_time * 1e3,
        tri_time * 1e3,
        report_time * 1e3
    );
    let mut buffer = Neighbourhood::new();
    for factor in [1.0, 2.0, 3.0] {
        let radius = factor * m.mean_edge_length();
        let mut visited = 0;
        let time = best(&mut || {
            visited = 0;
            for v in m.vertices() {
                m.radius_neighbourhood(v, radius, &mut buffer);
                visited += buffer.len();
            }
        });
        println!(
            "radius {factor} x mean edge: {:.2} M queries/s, {:.1} vertices each",
            m.vertex_count() as f64 / time / 1e6,
            visited as f64 / m.vertex_count() as f64
        );
    }
    let mut sum = 0usize;
    let ring_time = best(&mut || {
        for v in m.vertices() {
            sum += m.neighbours(v).map(|w| w.index()).sum::<usize>();
        }
    });
    println!(
        "1-ring circulation: {:.1} M vertices/s ({sum})",
        m.vertex_count() as f64 / ring_time / 1e6
    );
}
