//! The small dense linear algebra the engines and integrators share, on
//! row-major `n × n` slices and allocation-free: a Cholesky factorisation
//! for the reduced mass matrix (symmetric positive definite) and an LU with
//! partial pivoting for Rosenbrock's iteration matrix `I/(hγ) − J`.
//! Analyses that hold nalgebra matrices (the linearisation) use nalgebra's.

use trilimb_muscles::Real;

/// Solves `A x = b` in place for a symmetric positive-definite `n × n` row-major
/// `A` (overwritten by its Cholesky factor); `b` becomes `x`. In any number
/// type: eight lanes solve eight systems.
#[inline(always)]
pub(crate) fn cholesky_solve<T: Real>(a: &mut [T], b: &mut [T], n: usize) {
    cholesky_factor(a, n);
    cholesky_substitute(a, b, n);
}

/// The Cholesky factor `L` of the SPD row-major `a`, in its lower triangle.
/// Where the number type multiplies by reciprocals
/// ([`Real::MULTIPLY_BY_RECIPROCAL`]), the diagonal holds `1 / L_jj`
/// instead, for [`cholesky_substitute`].
#[inline(always)]
pub(crate) fn cholesky_factor<T: Real>(a: &mut [T], n: usize) {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.sqrt();
        let inv = if T::MULTIPLY_BY_RECIPROCAL {
            T::splat(1.0) / d
        } else {
            d
        };
        a[j * n + j] = inv;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = if T::MULTIPLY_BY_RECIPROCAL {
                s * inv
            } else {
                s / d
            };
        }
    }
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_factor`].
#[inline(always)]
pub(crate) fn cholesky_substitute<T: Real>(a: &[T], b: &mut [T], n: usize) {
    let pivot = |s: T, p: T| {
        if T::MULTIPLY_BY_RECIPROCAL {
            s * p
        } else {
            s / p
        }
    };
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = pivot(s, a[i * n + i]);
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = pivot(s, a[i * n + i]);
    }
}

/// LU factorisation with partial pivoting of the row-major `n × n` matrix
/// `a`, in place; `false` if it is singular or not finite.
pub(crate) fn lu_factorise(a: &mut [f64], pivots: &mut [usize], n: usize) -> bool {
    for col in 0..n {
        let mut p = col;
        let mut best = a[col * n + col].abs();
        for r in col + 1..n {
            let v = a[r * n + col].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        pivots[col] = p;
        if p != col {
            for j in 0..n {
                a.swap(col * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[col * n + col];
        for r in col + 1..n {
            let l = a[r * n + col] * inv;
            a[r * n + col] = l;
            if l != 0.0 {
                for j in col + 1..n {
                    a[r * n + j] -= l * a[col * n + j];
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factors of [`lu_factorise`].
pub(crate) fn lu_solve(lu: &[f64], pivots: &[usize], b: &mut [f64], n: usize) {
    for (i, &p) in pivots.iter().enumerate().take(n) {
        b.swap(i, p);
    }
    for i in 0..n {
        let mut sum = b[i];
        for j in 0..i {
            sum -= lu[i * n + j] * b[j];
        }
        b[i] = sum;
    }
    for i in (0..n).rev() {
        let mut sum = b[i];
        for j in i + 1..n {
            sum -= lu[i * n + j] * b[j];
        }
        b[i] = sum / lu[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_spd_system() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum())
            .collect();
        cholesky_solve(&mut a, &mut b, 3);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn lu_solves_a_system_that_needs_pivoting() {
        // A zero in the first pivot position forces a row swap.
        let a0 = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let x = [1.0, 2.0, 3.0];
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = (0..3).map(|j| a0[i * 3 + j] * x[j]).sum();
        }
        let mut a = a0;
        let mut piv = [0; 3];
        assert!(lu_factorise(&mut a, &mut piv, 3));
        lu_solve(&a, &piv, &mut b, 3);
        for (got, want) in b.iter().zip(x) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
    }
}
