use rsddpg_trainer::kernel::{Backend, Gemm, Scalar};
fn main() {
    for &(m, n, k, rsa, csa, ldb) in &[
        (1usize, 128usize, 128usize, 128usize, 1usize, 128usize),
        (128, 128, 1, 1, 128, 128),
        (3, 128, 128, 128, 1, 128),
        (128, 128, 3, 1, 128, 128),
        (256, 9, 128, 128, 1, 9),
        (1, 128, 128, 128, 1, 128),
        (128, 1, 128, 128, 1, 1),
        (3, 128, 128, 128, 1, 128),
        (128, 3, 128, 128, 1, 3),
        (6, 128, 256, 1, 6, 128),
        (9, 128, 256, 1, 9, 128),
    ] {
        eprintln!("{m} {n} {k} {rsa} {csa}");
        let a = vec![1.0f32; (m - 1) * rsa + (k - 1) * csa + 1];
        let b = vec![1.0f32; (k - 1) * ldb + n];
        let mut c = vec![0.0f32; m * n];
        let g = Gemm {
            m,
            n,
            k,
            rsa,
            csa,
            ldb,
            ldc: n,
            acc: false,
        };
        f32::gemm(Backend::Nalgebra, &g, &a, &b, &mut c);
        assert!(c.iter().all(|&v| v == k as f32));
    }
}
