//! The sample generators' structure: the sample counts Mitsuba rounds to, and the stratification each kind
//! promises, over one pixel's samples: `ldsampler`'s 2D points form a (0, m, 2)-net in base 2 (one point in every
//! elementary interval of area 1/n) and its 1D values one per stratum; `orthogonal`'s points one per cell of the
//! n-grid in each 1D projection and one per cell of the √n × √n grid.

use raylab::render::Sampler;
use raylab::scene::SamplerKind;

#[test]
fn sample_counts_are_rounded_as_mitsuba_rounds_them() {
    let count = |k, n| Sampler::sample_count(k, n);
    assert_eq!([1, 4, 5, 16, 17, 64, 65].map(|n| count(SamplerKind::LowDiscrepancy, n)), [4, 4, 16, 16, 64, 64, 256]);
    assert_eq!(
        [1, 4, 5, 9, 10, 25, 26, 49, 50].map(|n| count(SamplerKind::Orthogonal, n)),
        [4, 4, 9, 9, 25, 25, 49, 49, 121]
    );
    assert_eq!([1, 5, 10].map(|n| count(SamplerKind::Multijitter, n)), [1, 9, 16]);
    assert_eq!(count(SamplerKind::Independent, 7), 7);
}

/// Per dimension, the pixel's 2D points and its 1D values.
type Dimensions = (Vec<Vec<(f32, f32)>>, Vec<Vec<f32>>);

/// One pixel's samples: for each sample, its first `dims` 2D points and 1D values (alternating 2D, 1D).
fn pixel(kind: SamplerKind, spp: u32, pixel: u64, dims: usize) -> Dimensions {
    let mut s = Sampler::new(kind, spp, 7);
    let n = Sampler::sample_count(kind, spp);
    let (mut two, mut one) = (vec![Vec::new(); dims], vec![Vec::new(); dims]);
    for i in 0..n {
        s.start(pixel, i);
        for d in 0..dims {
            let p = s.next_2d();
            two[d].push((p.x, p.y));
            one[d].push(s.next_1d());
        }
    }
    (two, one)
}

#[test]
fn low_discrepancy_points_form_a_net() {
    for spp in [4, 16, 64, 256] {
        for px in [0u64, 1, 12345] {
            let (two, one) = pixel(SamplerKind::LowDiscrepancy, spp, px, 3);
            let n = spp as usize;
            let m = n.trailing_zeros();
            for (d, pts) in two.iter().enumerate() {
                for k in 0..=m {
                    // 2^k columns by 2^(m−k) rows: every cell holds one point.
                    let (cols, rows) = (1usize << k, 1usize << (m - k));
                    let mut seen = vec![0u32; n];
                    for &(x, y) in pts {
                        assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                        let cell = (y * rows as f32) as usize * cols + (x * cols as f32) as usize;
                        seen[cell] += 1;
                    }
                    assert!(seen.iter().all(|&c| c == 1), "spp {spp}, pixel {px}, dimension {d}, {cols}x{rows}");
                }
            }
            for vals in &one {
                let mut seen = vec![0u32; n];
                vals.iter().for_each(|&v| seen[(v * n as f32) as usize] += 1);
                assert!(seen.iter().all(|&c| c == 1), "1D, spp {spp}, pixel {px}");
            }
        }
    }
    // Pixels and dimensions get different scrambles and shuffles.
    let (a, _) = pixel(SamplerKind::LowDiscrepancy, 16, 0, 2);
    let (b, _) = pixel(SamplerKind::LowDiscrepancy, 16, 1, 2);
    assert_ne!(a[0], b[0]);
    assert_ne!(a[0], a[1]);
}

#[test]
fn orthogonal_points_are_stratified() {
    for spp in [4, 9, 25, 49] {
        let (two, one) = pixel(SamplerKind::Orthogonal, spp, 99, 2);
        let (n, r) = (spp as usize, (spp as f64).sqrt() as usize);
        for pts in &two {
            let (mut xs, mut ys, mut cells) = (vec![0; n], vec![0; n], vec![0; n]);
            for &(x, y) in pts {
                xs[(x * n as f32) as usize] += 1;
                ys[(y * n as f32) as usize] += 1;
                cells[(y * r as f32) as usize * r + (x * r as f32) as usize] += 1;
            }
            assert!(xs.iter().chain(&ys).chain(&cells).all(|&c| c == 1), "spp {spp}");
        }
        for vals in &one {
            let mut seen = vec![0; n];
            vals.iter().for_each(|&v| seen[(v * n as f32) as usize] += 1);
            assert!(seen.iter().all(|&c| c == 1), "1D, spp {spp}");
        }
    }
}
