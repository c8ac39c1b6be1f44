//! Behaviour of the bilateral mesh denoiser (thesis section 4.2): the sign of the update,
//! noise reduction, Jacobi updates, boundaries, parameter picking, determinism.

mod common;

use common::*;
use pss_core::mesh::HalfEdgeMesh;
use pss_core::{Point3, Real};
use pss_denoise::metrics::{MeshDistance, normal_error};
use pss_denoise::{
    BilateralDenoiser, BilateralKernel, BilateralParams, DenoiseError, Smoother, UniformLaplacian,
    VertexNormals, pick_parameters,
};

fn rms_z<S: Real>(p: &[Point3<S>]) -> f64 {
    (p.iter().map(|q| q.z.as_f64().powi(2)).sum::<f64>() / p.len() as f64).sqrt()
}

fn displaced_vertex_moves_back_in<S: Real>() {
    let mut mesh = grid::<S>(9);
    let centre = 4 * 9 + 4;
    let delta = 0.3;
    mesh.positions_mut()[centre].z = S::of_f64(delta);
    let params = BilateralParams {
        iterations: 1,
        ..BilateralParams::new(S::one(), S::of_f64(0.1))
    };
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(&mesh)
        .unwrap();
    let z = out[centre].z.as_f64();
    // The literal pseudo-code sign would send it to 2δ = 0.6; the right one brings it back
    // to the plane, up to what its tilted-free normal and the flat neighbours allow.
    assert!(z.abs() < 0.1 * delta, "{}: z = {z}", S::NAME);
    // The neighbours see the bump as an outlier (offset 0.3 = 3σ_s, weight e^-4.5) and
    // move little: only as much as the bump tilts their normals.
    let moved = out
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != centre)
        .map(|(_, p)| p.z.as_f64().abs())
        .fold(0.0, f64::max);
    eprintln!(
        "{}: centre {z:.5}, largest neighbour move {moved:.5}",
        S::NAME
    );
    assert!(
        moved < 0.2 * delta,
        "{}: a neighbour moved by {moved}",
        S::NAME
    );
}

#[test]
fn displaced_vertex_moves_back() {
    displaced_vertex_moves_back_in::<f32>();
    displaced_vertex_moves_back_in::<f64>();
}

fn noisy_plane_gets_flatter_in<S: Real>() {
    // Noise along the normals (z) of 0.3 × mean edge on a 30 × 30 grid.
    let clean = grid::<S>(30);
    let mesh = noisy(&clean, 0.3, 11);
    let params = BilateralParams::from_mesh(&mesh).unwrap();
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(&mesh)
        .unwrap();
    let (before, after) = (rms_z(mesh.positions()), rms_z(&out));
    // Averaging ~12 neighbours over 3 passes: a correct filter cuts the RMS height by more
    // than half (measured ≈ 0.3×); a wrong sign would grow it.
    assert!(
        after < 0.5 * before,
        "{}: rms z {before} -> {after}",
        S::NAME
    );
}

#[test]
fn noisy_plane_gets_flatter() {
    noisy_plane_gets_flatter_in::<f32>();
    noisy_plane_gets_flatter_in::<f64>();
}

fn noisy_sphere_in<S: Real>() -> (f64, f64, f64, f64) {
    let clean = sphere::<S>(4);
    let mesh = noisy(&clean, 0.4, 5);
    let params = BilateralParams::from_mesh(&mesh).unwrap();
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(&mesh)
        .unwrap();
    let f = faces(&clean);
    let truth = MeshDistance::new(clean.positions(), &f).unwrap();
    let e0 = normal_error(mesh.positions(), clean.positions(), &f).unwrap();
    let e1 = normal_error(&out, clean.positions(), &f).unwrap();
    let d0 = truth.stats(mesh.positions()).unwrap().mean;
    let d1 = truth.stats(&out).unwrap().mean;
    eprintln!(
        "sphere {}: normal error {e0:.2}° -> {e1:.2}°, distance {d0:.5} -> {d1:.5}",
        S::NAME
    );
    (e0, e1, d0, d1)
}

#[test]
fn noise_reduction_on_a_sphere_in_both_precisions() {
    let (e0, e1, d0, d1) = noisy_sphere_in::<f64>();
    // Measured: 32.9° -> ~3°, distance halved or better. The bounds leave room for seeds
    // and precision, and still fail for a filter that does nothing or amplifies.
    assert!(e1 < e0 / 4.0, "normal error {e0} -> {e1}");
    assert!(d1 < d0 / 2.0, "distance {d0} -> {d1}");
    let (f0, f1, g0, g1) = noisy_sphere_in::<f32>();
    // The two precisions run the same arithmetic: they agree to f32 rounding.
    assert!(
        (f0 - e0).abs() < 1e-2 && (f1 - e1).abs() < 1e-2,
        "{f1} vs {e1}"
    );
    assert!(
        (g0 - d0).abs() < 1e-5 && (g1 - d1).abs() < 1e-5,
        "{g1} vs {d1}"
    );
}

/// `a − b`, `a × b`, `a · b` on plain arrays: the hand computation below uses no library
/// vector type.
fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
#[allow(clippy::needless_range_loop)] // coordinates by index, as the formula writes them
fn one_pass_matches_the_thesis_update_computed_by_hand() {
    // A vertex (0) with an irregular, closed 1-ring of six vertices at distinct distances,
    // angles and heights (so distinct offsets h and face normals), and two vertices beyond
    // the ring: 7, hung on the ring edge 1–2 and within ρ = 2σ_c of vertex 0 (gathered, as
    // the neighbourhood is every vertex reachable through the mesh within ρ), and 8, hung
    // on the ring edge 3–4 and farther than ρ (left out).
    let p: [[f64; 3]; 9] = [
        [0.02, -0.01, 0.07],
        [1.00, 0.05, 0.10],
        [0.45, 0.90, -0.12],
        [-0.60, 0.70, 0.03],
        [-1.10, -0.15, 0.21],
        [-0.35, -0.95, -0.06],
        [0.70, -0.80, 0.15],
        [1.05, 0.85, 0.30],
        [-1.40, 0.95, -0.25],
    ];
    let t: [[u32; 3]; 8] = [
        [0, 1, 2],
        [0, 2, 3],
        [0, 3, 4],
        [0, 4, 5],
        [0, 5, 6],
        [0, 6, 1],
        [1, 7, 2],
        [3, 8, 4],
    ];
    let (sigma_c, sigma_s) = (0.8, 0.15);
    let rho = 2.0 * sigma_c;
    let positions: Vec<Point3<f64>> = p.iter().map(|c| Point3::from(*c)).collect();
    let mesh = HalfEdgeMesh::from_triangles(positions, &t).unwrap();
    let params = BilateralParams {
        iterations: 1,
        preserve_volume: false,
        ..BilateralParams::new(sigma_c, sigma_s)
    };
    assert_eq!(params.normal_rings, 1);
    assert!(!params.tangential_relaxation && !params.adaptive);
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(&mesh)
        .unwrap();

    // By hand. The normal: the area-weighted mean of the normals of the six faces around
    // vertex 0, i.e. the normalised sum of their cross products (each twice the area times
    // the unit normal).
    let v = p[0];
    let mut n = [0.0; 3];
    for [a, b, c] in &t[..6] {
        let x = cross3(
            sub3(p[*b as usize], p[*a as usize]),
            sub3(p[*c as usize], p[*a as usize]),
        );
        for k in 0..3 {
            n[k] += x[k];
        }
    }
    let len = dot3(n, n).sqrt();
    let n = [n[0] / len, n[1] / len, n[2] / len];
    // The neighbourhood: the ring and vertex 7 are within ρ; vertex 8 is not.
    let dist = |i: usize| dot3(sub3(p[i], v), sub3(p[i], v)).sqrt();
    for i in 1..=7 {
        assert!(dist(i) < rho, "vertex {i} at {} within ρ {rho}", dist(i));
    }
    assert!(dist(8) > rho, "vertex 8 at {} beyond ρ {rho}", dist(8));
    // Section 4.2: t = ‖v − q‖, h = ⟨n, q − v⟩ (the height of the neighbour over the
    // tangent plane, the sign that moves v towards its neighbours), W_c(t) = exp(−t²/2σ_c²),
    // W_s(h) = exp(−h²/2σ_s²), d = Σ W_c W_s h / Σ W_c W_s, v' = v + n·d.
    let (mut num, mut den) = (0.0, 0.0);
    let mut offsets = Vec::new();
    for q in &p[1..=7] {
        let tt = dist_between(v, *q);
        let h = dot3(n, sub3(*q, v));
        let wc = (-tt * tt / (2.0 * sigma_c * sigma_c)).exp();
        let ws = (-h * h / (2.0 * sigma_s * sigma_s)).exp();
        num += wc * ws * h;
        den += wc * ws;
        offsets.push(h);
    }
    // The offsets are distinct, so the weights matter: an unweighted mean would differ.
    let plain = offsets.iter().sum::<f64>() / offsets.len() as f64;
    let d = num / den;
    assert!((d - plain).abs() > 0.01, "d {d} vs plain mean {plain}");
    let expected = [v[0] + n[0] * d, v[1] + n[1] * d, v[2] + n[2] * d];
    let got = out[0];
    let moved = dot3(sub3(expected, v), sub3(expected, v)).sqrt();
    for k in 0..3 {
        let tol = 1e-12 * expected[k].abs().max(moved);
        assert!(
            (got[k] - expected[k]).abs() <= tol,
            "coordinate {k}: {} vs hand-computed {} (d = {d})",
            got[k],
            expected[k]
        );
    }
    // And the move itself (the library's d), to 1e-12 relative of the hand-computed d
    // (measured d = −5.755e-4: the subtraction loses ~1e-17 / 6e-4 ≈ 2e-14 relative).
    let dv = sub3([got[0], got[1], got[2]], v);
    let d_lib = dot3(dv, n);
    eprintln!("hand-computed d = {d:.15}, library's {d_lib:.15}");
    assert!(
        (d_lib - d).abs() <= 1e-12 * d.abs(),
        "library d {d_lib} vs hand-computed {d}"
    );
}

fn dist_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot3(sub3(a, b), sub3(a, b)).sqrt()
}

/// One pass from the mesh's own queries, vertex by vertex: the definition that the
/// filter's renumbered, fused inner loop must reproduce bit for bit. The neighbours are
/// `input`'s radius neighbourhoods (gathered once, from the positions the filter started
/// from), those still within ρ of the vertex in `mesh`'s positions.
fn reference_pass(
    mesh: &HalfEdgeMesh<f64>,
    input: &HalfEdgeMesh<f64>,
    kernel: &BilateralKernel<f64>,
    rings: usize,
) -> Vec<Point3<f64>> {
    let mut buf = pss_core::mesh::Neighbourhood::new();
    (0..mesh.vertex_count())
        .map(|v| {
            let id = pss_core::mesh::VertexId(v as u32);
            mesh.k_ring(id, rings, &mut buf);
            let sum = buf
                .faces()
                .iter()
                .fold(pss_core::Vector3::zeros(), |s, &f| {
                    s + mesh.face_area_vector(f)
                });
            let p = mesh.position(id);
            if sum.norm() == 0.0 {
                return p;
            }
            let n = sum / sum.norm();
            input.radius_neighbourhood(id, kernel.radius(), &mut buf);
            let q = buf.vertices()[1..]
                .iter()
                .map(|&u| mesh.position(u))
                .filter(|q| (q - p).norm_squared() <= kernel.radius() * kernel.radius());
            p + n * kernel.offset(&p, &n, q)
        })
        .collect()
}

#[test]
fn matches_the_mesh_queries_bit_for_bit() {
    for mesh in [
        noisy(&grid::<f64>(15), 0.4, 4),
        noisy(&sphere::<f64>(3), 0.5, 5),
    ] {
        let d = BilateralParams::from_mesh(&mesh).unwrap();
        let kernel = BilateralKernel::new(d.sigma_c, d.sigma_s).unwrap();
        for rings in 1..=3 {
            let params = BilateralParams {
                iterations: 1,
                normal_rings: rings,
                preserve_volume: false,
                ..d
            };
            let out = BilateralDenoiser::new(params)
                .unwrap()
                .smooth(&mesh)
                .unwrap();
            assert_eq!(
                out,
                reference_pass(&mesh, &mesh, &kernel, rings),
                "rings {rings}"
            );
        }
    }
    // Three passes with the volume restored after each, on a closed mesh, over the
    // neighbourhoods of the input.
    let mesh = noisy(&sphere::<f64>(3), 0.5, 5);
    let d = BilateralParams::from_mesh(&mesh).unwrap();
    let kernel = BilateralKernel::new(d.sigma_c, d.sigma_s).unwrap();
    let tris: Vec<[u32; 3]> = mesh
        .faces()
        .map(|f| mesh.face_vertices(f).map(|v| v.0))
        .collect();
    let target = pss_denoise::surface::volume_and_centroid(mesh.positions(), &tris).0;
    let mut work = mesh.clone();
    for _ in 0..3 {
        let mut next = reference_pass(&work, &mesh, &kernel, 1);
        pss_denoise::volume::restore_volume(&mut next, &tris, target).unwrap();
        work.set_positions(next).unwrap();
    }
    let out = BilateralDenoiser::new(d).unwrap().smooth(&mesh).unwrap();
    assert_eq!(out, work.positions());
}

/// For the border vertices of a `n × n` grid (corners left out): the mean in-plane
/// displacement length, the mean inward displacement (positive: the border shrank), and
/// the RMS height before and after.
fn border_change(mesh: &HalfEdgeMesh<f64>, out: &[Point3<f64>], n: usize) -> (f64, f64, f64, f64) {
    let last = (n - 1) as f64;
    let before = mesh.positions();
    let (mut drift, mut inward, mut r0, mut r1, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for v in mesh.vertices().filter(|&v| mesh.is_boundary_vertex(v)) {
        let (p, q) = (before[v.index()], out[v.index()]);
        let (dx, dy) = (q.x - p.x, q.y - p.y);
        // The inward direction of the side the vertex lies on.
        let on_x = p.x == 0.0 || p.x == last;
        let on_y = p.y == 0.0 || p.y == last;
        if on_x && on_y {
            continue;
        }
        let side = if p.x == 0.0 {
            dx
        } else if p.x == last {
            -dx
        } else if p.y == 0.0 {
            dy
        } else {
            -dy
        };
        drift += (dx * dx + dy * dy).sqrt();
        inward += side;
        r0 += p.z * p.z;
        r1 += q.z * q.z;
        count += 1.0;
    }
    (
        drift / count,
        inward / count,
        (r0 / count).sqrt(),
        (r1 / count).sqrt(),
    )
}

#[test]
fn open_border_neither_shrinks_nor_frays() {
    let n = 30;
    let mesh = noisy(&grid::<f64>(n), 0.3, 4);
    let params = BilateralParams::from_mesh(&mesh).unwrap();
    let denoiser = BilateralDenoiser::new(params).unwrap();
    assert!(
        !denoiser.preserves_volume_of(&mesh),
        "an open grid has no volume"
    );
    let out = denoiser.smooth(&mesh).unwrap();
    let (drift, inward, r0, r1) = border_change(&mesh, &out, n);
    eprintln!(
        "bilateral border: drift {drift:.4}, inward {inward:.4} (edge 1), roughness {r0:.3} -> {r1:.3}"
    );
    // Border vertices move along their normals only. Those tilt with the noise, so the
    // vertices drift sideways by about (move ≈ 0.3) × sin(tilt ≈ 15°) ≈ 0.08 edge, in no
    // preferred direction: the mean inward motion, the shrinkage, is a few hundredths.
    assert!(drift < 0.1, "border drift {drift}");
    assert!(inward.abs() < 0.02, "border moved inwards by {inward}");
    // No fraying: the border is smoothed like the interior, not left rough or roughened.
    assert!(r1 < 0.8 * r0, "border roughness {r0} -> {r1}");
    // The check can fail: a Laplacian that moves its border pulls it in far more.
    let free = UniformLaplacian {
        fix_boundary: false,
        ..UniformLaplacian::new(3)
    };
    let (_, lap_inward, _, _) = border_change(&mesh, &free.smooth(&mesh).unwrap(), n);
    eprintln!("free-border laplacian: inward {lap_inward:.4}");
    assert!(lap_inward > 0.1, "laplacian inward {lap_inward}");
    // The noise rule relaxes interior vertices within their tangent planes but not the
    // border's, which still move along their normals only: no shrinking, no fraying.
    let rule = BilateralParams::adaptive_from_mesh(&mesh).unwrap();
    let out = BilateralDenoiser::new(rule).unwrap().smooth(&mesh).unwrap();
    let (drift, inward, r0, r1) = border_change(&mesh, &out, n);
    eprintln!(
        "noise rule border: drift {drift:.4}, inward {inward:.4} (edge 1), roughness {r0:.3} -> {r1:.3}"
    );
    assert!(drift < 0.1, "border drift {drift}");
    assert!(inward.abs() < 0.02, "border moved inwards by {inward}");
    assert!(r1 < 0.8 * r0, "border roughness {r0} -> {r1}");
}

#[test]
fn tangential_relaxation_evens_a_flat_mesh_without_leaving_it() {
    // A flat grid whose interior vertices are jittered within the plane only: the surface is
    // exactly the plane, so the filter itself has nothing to do, and the relaxation must even
    // the vertices out without moving any off the plane or moving the border.
    let n = 20;
    let clean = grid::<f64>(n);
    let mut jittered = clean.positions().to_vec();
    for (i, p) in jittered.iter_mut().enumerate() {
        let v = pss_core::mesh::VertexId(i as u32);
        if !clean.is_boundary_vertex(v) {
            // A fixed pseudo-random jitter of up to 0.3 edges in x and y.
            let h = (i as f64 * 12.9898).sin() * 43758.5453;
            let k = (i as f64 * 78.233).sin() * 12345.678;
            p.x += 0.3 * (2.0 * (h - h.floor()) - 1.0);
            p.y += 0.3 * (2.0 * (k - k.floor()) - 1.0);
        }
    }
    let mesh = with_positions(&clean, jittered);
    // The regular grid is a fixed point of the relaxation (each interior vertex is the
    // centroid of its symmetric 1-ring), so evening out shows as the RMS distance to it.
    let spread = |p: &[Point3<f64>]| {
        let sum: f64 = p
            .iter()
            .zip(clean.positions())
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        (sum / p.len() as f64).sqrt()
    };
    let params = BilateralParams {
        tangential_relaxation: false,
        ..BilateralParams::new(1.0, 0.3)
    };
    let still = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(&mesh)
        .unwrap();
    assert_eq!(still, mesh.positions(), "a plane is left as it is");
    let relaxed = BilateralDenoiser::new(BilateralParams {
        tangential_relaxation: true,
        ..params
    })
    .unwrap()
    .smooth(&mesh)
    .unwrap();
    let (before, after) = (spread(mesh.positions()), spread(&relaxed));
    eprintln!("RMS distance to the regular grid {before:.4} -> {after:.4}");
    assert!(after < 0.5 * before, "{before} -> {after}");
    for (v, (p, q)) in mesh.vertices().zip(mesh.positions().iter().zip(&relaxed)) {
        assert_eq!(q.z, 0.0, "vertex {v:?} left the plane");
        if mesh.is_boundary_vertex(v) {
            assert_eq!(p, q, "border vertex {v:?} moved");
        }
    }
}

#[test]
fn picks_parameters_from_a_known_neighbourhood() {
    // The parabolic cylinder z = c x² over the grid: at the centre the normal is +z, and the
    // offsets of the neighbours within r are c x_i², whose deviation the test computes by
    // brute force over the grid points (all connected to the centre within r).
    let n = 21;
    let c = 0.05;
    let mut mesh = grid::<f64>(n);
    let centre = (n / 2) * n + n / 2;
    let mid = (n / 2) as f64;
    for p in mesh.positions_mut() {
        p.z = c * (p.x - mid).powi(2);
    }
    let r = 3.2;
    let picked = pick_parameters(&mesh, centre, r).unwrap();
    let o = mesh.position(pss_core::mesh::VertexId(centre as u32));
    let offsets: Vec<f64> = mesh
        .positions()
        .iter()
        .enumerate()
        .filter(|&(i, p)| i != centre && (p - o).norm() <= r)
        .map(|(_, p)| p.z - o.z)
        .collect();
    let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
    let sd =
        (offsets.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / offsets.len() as f64).sqrt();
    assert_eq!(picked.sigma_c, r);
    assert_eq!(picked.neighbours, offsets.len());
    assert!((picked.mean_offset - mean).abs() < 1e-12);
    assert!(
        (picked.sigma_s - sd).abs() < 1e-12,
        "{} vs {sd}",
        picked.sigma_s
    );
    // Errors: no such vertex, a bad radius, too few neighbours, a flat neighbourhood.
    assert!(matches!(
        pick_parameters(&mesh, n * n, r),
        Err(DenoiseError::VertexOutOfRange { .. })
    ));
    assert!(pick_parameters(&mesh, centre, -1.0).is_err());
    assert!(matches!(
        pick_parameters(&mesh, centre, 0.5),
        Err(DenoiseError::TooFewNeighbours { .. })
    ));
    assert!(
        pick_parameters(&grid::<f64>(5), 12, 2.0).is_err(),
        "flat: σ_s would be 0"
    );
}

#[test]
fn defaults_follow_the_mesh() {
    let clean = grid::<f64>(30);
    let mesh = noisy(&clean, 0.4, 9);
    let d = BilateralParams::from_mesh(&mesh).unwrap();
    assert_eq!(d.sigma_c, mesh.mean_edge_length());
    // σ_s estimates the noise: the median deviation of the offsets within 2σ_c. With
    // noise σ = 0.4 × edge it measures ≈ 1.15σ here (curvature-free, so noise alone: the
    // neighbours' own noise and the normal's tilt); the bounds allow a factor of two.
    let sigma = 0.4 * clean.mean_edge_length();
    eprintln!("default sigma-s / noise sigma = {:.3}", d.sigma_s / sigma);
    assert!(
        d.sigma_s > 0.5 * sigma && d.sigma_s < 2.6 * sigma,
        "{} vs {sigma}",
        d.sigma_s
    );
    assert!((d.iterations, d.normal_rings, d.preserve_volume) == (3, 1, true));
    assert!(
        BilateralDenoiser::new(BilateralParams {
            normal_rings: 0,
            ..d
        })
        .is_err()
    );
    assert!(BilateralDenoiser::new(BilateralParams { sigma_s: 0.0, ..d }).is_err());
}

#[test]
fn same_bits_at_one_and_many_threads() {
    let mesh = noisy(&sphere::<f64>(3), 0.5, 3);
    let run = |threads: usize, rings: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            // The 2-ring run also takes the noise rule's mean-shift normals and relaxation.
            let params = if rings == 1 {
                BilateralParams::from_mesh(&mesh).unwrap()
            } else {
                BilateralParams::adaptive_from_mesh(&mesh).unwrap()
            };
            let params = BilateralParams {
                normal_rings: rings,
                ..params
            };
            BilateralDenoiser::new(params)
                .unwrap()
                .smooth(&mesh)
                .unwrap()
        })
    };
    for rings in [1, 2] {
        let one = run(1, rings);
        assert_eq!(one, run(4, rings), "rings {rings}");
        assert_eq!(one, run(3, rings), "rings {rings}");
    }
}

#[test]
fn k_ring_normals_help_on_very_noisy_data() {
    // Section 4.2.5: "For extremely noisy data, the normal to a vertex is computed using the
    // k-ring". On a sphere at noise 0.7 × edge the 2-ring normals give the lower error.
    let clean = sphere::<f64>(4);
    let mesh = noisy(&clean, 0.7, 8);
    let f = faces(&clean);
    let base = BilateralParams::from_mesh(&mesh).unwrap();
    let error = |rings| {
        let p = BilateralParams {
            normal_rings: rings,
            ..base
        };
        let out = BilateralDenoiser::new(p).unwrap().smooth(&mesh).unwrap();
        normal_error(&out, clean.positions(), &f).unwrap()
    };
    let (one, two) = (error(1), error(2));
    eprintln!("sphere at 0.7: 1-ring normals {one:.2}°, 2-ring {two:.2}°");
    assert!(two < one, "{two} vs {one}");
}

#[test]
fn adaptive_passes_follow_the_noise_and_stop() {
    let clean = sphere::<f64>(4);
    let mesh = noisy(&clean, 0.5, 7);
    let rule = BilateralParams::adaptive_from_mesh(&mesh).unwrap();
    let defaults = BilateralParams::from_mesh(&mesh).unwrap();
    assert_eq!(
        (rule.sigma_c, rule.sigma_s),
        (defaults.sigma_c, defaults.sigma_s)
    );
    assert!(rule.adaptive && rule.iterations == pss_denoise::bilateral::ADAPTIVE_MAX_ITERATIONS);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                BilateralDenoiser::new(rule)
                    .unwrap()
                    .smooth_reporting(&mesh)
                    .unwrap()
            })
    };
    let (out, passes) = run(1);
    assert_eq!(
        (out.clone(), passes.clone()),
        run(3),
        "same bits at any thread count"
    );
    eprintln!(
        "sphere at 0.5, {}-ring: {} passes, spread {:?}",
        rule.normal_rings,
        passes.count(),
        passes.spread
    );
    // The first pass runs with the given σ_s; every later one measured the noise at least
    // 15% lower than before it, and σ_s follows that measure.
    assert_eq!(passes.sigma_s[0], rule.sigma_s);
    assert_eq!(passes.spread.len(), passes.count());
    assert!(
        passes.count() >= 2 && passes.count() < rule.iterations,
        "{passes:?}"
    );
    for t in 1..passes.count() {
        assert!(
            passes.spread[t] <= 0.85 * passes.spread[t - 1],
            "{passes:?}"
        );
        let expected = rule.sigma_s * passes.spread[t] / passes.spread[0];
        assert!((passes.sigma_s[t] - expected).abs() <= 1e-12 * expected);
    }
    // With the defaults' normals (1-ring, area-weighted) the first spread is the defaults'
    // statistic, over the same neighbourhoods with the same normals.
    let one_ring = BilateralParams {
        normal_rings: 1,
        normals: VertexNormals::AreaWeighted,
        ..rule
    };
    let (_, first) = BilateralDenoiser::new(one_ring)
        .unwrap()
        .smooth_reporting(&mesh)
        .unwrap();
    assert!(
        (first.spread[0] - defaults.sigma_s).abs() < 1e-9 * defaults.sigma_s,
        "{} vs {}",
        first.spread[0],
        defaults.sigma_s
    );
    let f = faces(&clean);
    let fixed = BilateralDenoiser::new(defaults)
        .unwrap()
        .smooth(&mesh)
        .unwrap();
    let (e0, e_fixed, e_rule) = (
        normal_error(mesh.positions(), clean.positions(), &f).unwrap(),
        normal_error(&fixed, clean.positions(), &f).unwrap(),
        normal_error(&out, clean.positions(), &f).unwrap(),
    );
    eprintln!("normal error {e0:.2}° -> defaults {e_fixed:.2}°, rule {e_rule:.2}°");
    assert!(e_rule < e0 / 4.0, "{e0} -> {e_rule}");
}
