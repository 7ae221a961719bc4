//! Small dense linear algebra for the continuation: Gaussian elimination with partial pivoting
//! and null vectors of full-rank (n − 1) × n matrices (by cofactors).

/// Solve a x = b (N × N) by Gaussian elimination with partial pivoting; None if singular.
pub fn solve<const N: usize>(a: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let (mut a, mut b) = (*a, *b);
    for c in 0..N {
        let p = (c..N).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if !(a[p][c].abs() > 0.0) || !a[p][c].is_finite() {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        let pivot = a[c];
        for r in c + 1..N {
            let f = a[r][c] / pivot[c];
            for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn det3(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Unit null vector of a 2 × 3 matrix (the cross product of its rows); None if rank < 2.
pub fn null_vector(j: &[[f64; 3]; 2]) -> Option<[f64; 3]> {
    let (a, b) = (j[0], j[1]);
    let t = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    unit(t)
}

/// Unit null vector of a 3 × 4 matrix: tᵢ = (−1)ⁱ det(j without column i); None if rank < 3.
pub fn null_vector4(j: &[[f64; 4]; 3]) -> Option<[f64; 4]> {
    let minor = |skip: usize| {
        let mut m = [[0.0; 3]; 3];
        for (row, src) in m.iter_mut().zip(j) {
            let kept = src.iter().enumerate().filter(|(c, _)| *c != skip).map(|(_, v)| *v);
            for (dst, v) in row.iter_mut().zip(kept) {
                *dst = v;
            }
        }
        det3(m)
    };
    unit([minor(0), -minor(1), minor(2), -minor(3)])
}

fn unit<const N: usize>(t: [f64; N]) -> Option<[f64; N]> {
    let n = t.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n > 0.0 && n.is_finite()).then(|| t.map(|x| x / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_finds_null_vectors() {
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let x = solve(&a, &[5.0, 3.0, 6.0]).unwrap();
        for (r, want) in a.iter().zip([5.0, 3.0, 6.0]) {
            let got: f64 = r.iter().zip(&x).map(|(p, q)| p * q).sum();
            assert!((got - want).abs() < 1e-14);
        }
        assert!(solve(&[[1.0, 2.0], [2.0, 4.0]], &[1.0, 1.0]).is_none());
        let j = [[1.0, 2.0, 3.0], [0.0, 1.0, -1.0]];
        let t = null_vector(&j).unwrap();
        for r in j {
            assert!(r.iter().zip(&t).map(|(p, q)| p * q).sum::<f64>().abs() < 1e-15);
        }
        let j4 = [[1.0, 2.0, 0.0, 1.0], [0.0, 1.0, 3.0, -1.0], [2.0, 0.0, 1.0, 1.0]];
        let t4 = null_vector4(&j4).unwrap();
        for r in j4 {
            assert!(r.iter().zip(&t4).map(|(p, q)| p * q).sum::<f64>().abs() < 1e-14);
        }
        assert!((t4.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-15);
    }
}
