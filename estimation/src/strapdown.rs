//! Planar gyroscope-free accelerometer strapdown (paper section 3.1, ref. \[39\]).
//!
//! Accelerometer `i` at body position `r_i` reads `a_i = a_C + theta_ddot E r_i - theta_dot^2 r_i`.
//! Stacking the three biaxial readings gives six linear equations `A z = a` in
//! `z = [a_Cx, a_Cy, theta_ddot, theta_dot^2]`, with rows
//! `a_ix = a_Cx - theta_ddot r_iy - theta_dot^2 r_ix` and
//! `a_iy = a_Cy + theta_ddot r_ix - theta_dot^2 r_iy`, solved once and for all by the
//! pseudo-inverse `A^+ = (A^T A)^{-1} A^T`.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};
use vehicle::sensors::check_acc_geometry;

/// Largest accepted condition number of the design matrix `A`.
const MAX_CONDITION: f64 = 1e4;

/// Least-squares strapdown solution at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrapdownSolution {
    /// Body-frame acceleration of C, m/s^2 (`a_C = (v' - omega v_lat, v_lat' + omega v)`).
    pub a_c: [f64; 2],
    /// Yaw acceleration, rad/s^2.
    pub theta_ddot: f64,
    /// Squared yaw rate, (rad/s)^2; may come out slightly negative with noisy readings.
    pub theta_dot_sq: f64,
    /// Euclidean norm of the residual `a - A z` over the six readings, m/s^2 (0 for exact data).
    pub residual_norm: f64,
}

/// Accelerometer array geometry with its precomputed pseudo-inverse (ref. \[39\], planar).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Strapdown {
    positions: [[f64; 2]; 3],
    /// `A^+`, 4 x 6, row-major.
    pinv: [[f64; 6]; 4],
    /// `(A^T A)^{-1}`: the solution covariance per unit reading variance.
    unit_cov: [[f64; 4]; 4],
    condition: f64,
}

/// Design matrix `A` (6 x 4) of the stacked accelerometer equations (ref. \[39\], planar).
pub fn design_matrix(positions: &[[f64; 2]; 3]) -> SMatrix<f64, 6, 4> {
    let mut a = SMatrix::<f64, 6, 4>::zeros();
    for (i, r) in positions.iter().enumerate() {
        let (rx, ry) = (r[0], r[1]);
        a.set_row(2 * i, &nalgebra::RowVector4::new(1.0, 0.0, -ry, -rx));
        a.set_row(2 * i + 1, &nalgebra::RowVector4::new(0.0, 1.0, rx, -ry));
    }
    a
}

impl Strapdown {
    /// Builds the array from the three body-frame mounting points (relative to C), m.
    pub fn new(positions: [[f64; 2]; 3]) -> Result<Self, String> {
        // finite, pairwise distinct, not collinear: the plant's own check of its mounting points
        check_acc_geometry(&positions)?;
        let a = design_matrix(&positions);
        let ata = a.transpose() * a;
        let eig = ata.symmetric_eigen().eigenvalues;
        let (lmin, lmax) = (eig.min(), eig.max());
        let condition = if lmin > 0.0 { (lmax / lmin).sqrt() } else { f64::INFINITY };
        if !condition.is_finite() || condition > MAX_CONDITION {
            return Err(format!(
                "accelerometer design matrix is ill-conditioned (condition number {condition:.3e} > {MAX_CONDITION:e}) \
                 for positions {positions:?}: spread the accelerometers over a larger area"
            ));
        }
        let inv = ata
            .try_inverse()
            .ok_or_else(|| format!("accelerometer normal matrix A^T A is singular for positions {positions:?}"))?;
        let p = inv * a.transpose();
        let mut pinv = [[0.0; 6]; 4];
        let mut unit_cov = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..6 {
                pinv[i][j] = p[(i, j)];
            }
            for j in 0..4 {
                unit_cov[i][j] = inv[(i, j)];
            }
        }
        Ok(Self { positions, pinv, unit_cov, condition })
    }

    /// The mounting points, m.
    pub fn positions(&self) -> [[f64; 2]; 3] {
        self.positions
    }

    /// Condition number of the design matrix `A` (1 would be isotropic in all four unknowns).
    pub fn condition_number(&self) -> f64 {
        self.condition
    }

    /// `(A^T A)^{-1}`: covariance of `[a_Cx, a_Cy, theta_ddot, theta_dot^2]` per unit reading variance.
    pub fn unit_covariance(&self) -> [[f64; 4]; 4] {
        self.unit_cov
    }

    /// Least-squares `[a_Cx, a_Cy, theta_ddot, theta_dot^2] = A^+ a` with the residual norm (ref. \[39\]).
    pub fn solve(&self, acc: &[[f64; 2]; 3]) -> StrapdownSolution {
        let a = SVector::<f64, 6>::from_iterator(acc.iter().flatten().copied());
        let mut z = [0.0; 4];
        for (i, zi) in z.iter_mut().enumerate() {
            *zi = (0..6).map(|j| self.pinv[i][j] * a[j]).sum();
        }
        let fitted = design_matrix(&self.positions) * SVector::<f64, 4>::from(z);
        StrapdownSolution {
            a_c: [z[0], z[1]],
            theta_ddot: z[2],
            theta_dot_sq: z[3],
            residual_norm: (a - fitted).norm(),
        }
    }

    /// Readings of an exact rigid-body motion: `a_i = a_C + theta_ddot E r_i - theta_dot^2 r_i`.
    pub fn readings(&self, a_c: [f64; 2], theta_ddot: f64, theta_dot: f64) -> [[f64; 2]; 3] {
        vehicle::sensors::specific_force(a_c, theta_ddot, theta_dot * theta_dot, &self.positions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle::sensors::DEFAULT_ACC_POSITIONS;

    #[test]
    fn default_geometry_is_well_conditioned() {
        let s = Strapdown::new(DEFAULT_ACC_POSITIONS).unwrap();
        assert!(s.condition_number() < 3.0, "{}", s.condition_number());
        // Isotropic triangle centred on C: a_C variance 1/3 per axis, (A^T A) diagonal.
        let c = s.unit_covariance();
        assert!((c[0][0] - 1.0 / 3.0).abs() < 1e-12 && (c[3][3] - 1.0 / 0.75).abs() < 1e-12, "{c:?}");
    }

    #[test]
    #[allow(clippy::type_complexity)]
    fn ls_recovers_rigid_body_motion() {
        // (positions, a_C, theta_ddot, theta_dot)
        let skew = [[1.2, 0.3], [-0.7, 0.9], [0.1, -1.4]];
        let offset = [[2.0, 1.0], [2.5, 1.2], [2.1, 1.8]]; // array not around C
        let cases: [([[f64; 2]; 3], [f64; 2], f64, f64); 6] = [
            (DEFAULT_ACC_POSITIONS, [0.0, 0.0], 0.0, 0.0),
            (DEFAULT_ACC_POSITIONS, [3.2, -6.4], 0.7, -0.8),
            (DEFAULT_ACC_POSITIONS, [-1.0, 2.0], -5.0, 1.3),
            (skew, [0.4, 6.1], 2.5, 0.9),
            (offset, [-7.0, 0.3], -0.2, -2.0),
            (offset, [0.0, 0.0], 0.0, 3.0),
        ];
        for (pos, a_c, tdd, td) in cases {
            let s = Strapdown::new(pos).unwrap();
            let acc = s.readings(a_c, tdd, td);
            // exact to round-off: 1e-12 relative to the readings' scale and the conditioning
            let tol = 1e-12 * s.condition_number() * acc.iter().flatten().fold(1.0f64, |m, a| m.max(a.abs()));
            let sol = s.solve(&acc);
            let err = [sol.a_c[0] - a_c[0], sol.a_c[1] - a_c[1], sol.theta_ddot - tdd, sol.theta_dot_sq - td * td];
            assert!(err.iter().all(|e| e.abs() < tol), "{pos:?}: {err:?} (tol {tol:.1e})");
            assert!(sol.residual_norm < tol, "{}", sol.residual_norm);
        }
    }

    #[test]
    fn residual_detects_inconsistent_readings() {
        let s = Strapdown::new(DEFAULT_ACC_POSITIONS).unwrap();
        let mut acc = s.readings([1.0, 0.0], 0.0, 0.5);
        acc[0][0] += 0.1;
        let sol = s.solve(&acc);
        assert!(sol.residual_norm > 0.01 && sol.residual_norm < 0.1, "{}", sol.residual_norm);
    }

    #[test]
    fn bad_geometry_is_err() {
        let cases: [([[f64; 2]; 3], &str); 6] = [
            ([[0.3, 0.3]; 3], "coincident"),
            ([[0.0, 0.5], [0.0, 0.5], [0.4, -0.25]], "coincide"),
            ([[0.0, 0.5], [0.4, -0.25], [0.4, -0.25]], "coincide"),
            ([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], "collinear"),
            ([[-1.0, 0.2], [0.0, 0.2], [3.0, 0.2]], "collinear"),
            ([[0.0, f64::NAN], [1.0, 0.0], [0.0, 1.0]], "finite"),
        ];
        for (pos, why) in cases {
            let e = Strapdown::new(pos).unwrap_err();
            assert!(e.contains(why), "{pos:?}: {e}");
        }
        // tiny (but valid-looking) array: ill-conditioned in theta_ddot / theta_dot^2 against a_C
        // and an array far from C (theta_ddot, theta_dot^2 nearly confounded with a_C)
        for pos in
            [[[0.0, 5e-5], [-4.3e-5, -2.5e-5], [4.3e-5, -2.5e-5]], [[500.0, 0.5], [499.57, -0.25], [500.43, -0.25]]]
        {
            let e = Strapdown::new(pos).unwrap_err();
            assert!(e.contains("ill-conditioned"), "{pos:?}: {e}");
        }
    }
}
