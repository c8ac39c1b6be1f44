//! A weight defined outside pss-mls: Wendland's compactly supported C² function
//! θ(d) = (1 − x)⁴(4x + 1), x = d/h, plugged into the MLS operator with the thesis solver.
//!
//! Run with `cargo run --release -p pss-mls --example custom_weight`.

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real};
use pss_mls::{Degree, MlsError, MlsSurface, ThesisSolver, Weight, default_radius};

/// Wendland's ψ₃,₁: smooth, positive definite, zero beyond h.
struct Wendland<S> {
    h: S,
}

impl<S: Real> Weight<S> for Wendland<S> {
    fn h(&self) -> S {
        self.h
    }

    fn radius(&self) -> S {
        self.h
    }

    fn eval(&self, d2: S, _index: usize) -> (S, S) {
        let x = d2.sqrt() / self.h;
        if x >= S::one() {
            return (S::zero(), S::zero());
        }
        let one = S::one();
        let four = S::of_f64(4.0);
        let a = one - x;
        let theta = a * a * a * a * (four * x + one);
        // θ'(d) = −20x(1 − x)³/h, and dθ/d(d²) = θ'(d)/(2d) = −10(1 − x)³/h².
        let slope = -S::of_f64(10.0) * a * a * a / (self.h * self.h);
        (theta, slope)
    }
}

fn main() -> Result<(), MlsError> {
    // 2000 points on the unit sphere, then project points 0.02 off it.
    let n = 2000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points: Vec<Point3<f64>> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Point3::new(rho * phi.cos(), rho * phi.sin(), z)
        })
        .collect();
    let index = KdTreeIndex::new(&points);
    let radius = default_radius(&points, &index)?;
    let weight = Wendland { h: radius };
    let surface = MlsSurface::new(
        &points,
        &index,
        weight,
        ThesisSolver::default(),
        Degree::new(2)?,
    )?;
    let queries: Vec<Point3<f64>> = points.iter().step_by(200).map(|p| p * 1.02).collect();
    // Outward normals orient the planes, so curvature is positive (1/R = 1).
    let normals: Vec<_> = queries.iter().map(|q| q.coords.normalize()).collect();
    println!("Wendland weight, support {radius:.4}, degree 2, thesis solver");
    for (q, p) in queries
        .iter()
        .zip(surface.project_all(&queries, Some(&normals))?)
    {
        let p = p?;
        println!(
            "{:>8.4} {:>8.4} {:>8.4} -> |P(r)| - 1 = {:+.2e}, k1 = {:.4}, k2 = {:.4}, {} neighbours",
            q.x,
            q.y,
            q.z,
            p.point.coords.norm() - 1.0,
            p.curvature.k1,
            p.curvature.k2,
            p.diagnostics.neighbours
        );
    }
    Ok(())
}
