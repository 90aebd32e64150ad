use super::*;

use crate::real::test_bits::Bits;

/// The exponents of the example scenes, and some around them.
const EXPONENTS: [f32; 14] = [
    1.0, 2.0, 4.0, 5.0, 8.0, 10.0, 20.0, 30.0, 40.0, 60.0, 100.0, 200.0, 400.0, 0.37,
];

/// Bases and exponents where the special cases are.
fn specials() -> Vec<f32> {
    let mut v = vec![
        0.0,
        1.0,
        2.0,
        0.5,
        3.0,
        f32::MIN_POSITIVE,
        f32::from_bits(1),
        f32::from_bits(0x007f_ffff),
        f32::MAX,
        f32::INFINITY,
        f32::NAN,
        f32::from_bits(0x7f80_0001), // a signalling NaN
        f32::EPSILON,
        1.0 - f32::EPSILON / 2.0,
        1.0 + f32::EPSILON,
        127.0,
        128.0,
        -149.5,
        0.1,
    ];
    v.extend(v.clone().iter().map(|x| -x));
    v
}

/// Whether `a` and `b` are the same f32, NaNs of any payload alike.
fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// The system's `powf` is glibc's FMA variant: the one whose bits
/// [`powf`] claims.
fn libm_is_glibc_fma() -> bool {
    #[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
    {
        std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

/// Compares `powf` with the C library's on `x`, `y`, naming the first
/// difference.
fn check_libm(x: f32, y: f32) {
    let (ours, libm) = (powf(x, y), x.powf(y));
    assert!(
        same(ours, libm),
        "powf({x:e} [{:#x}], {y:e} [{:#x}]) = {ours:e} [{:#x}], glibc {libm:e} [{:#x}]",
        x.to_bits(),
        y.to_bits(),
        ours.to_bits(),
        libm.to_bits()
    );
}

#[test]
fn matches_glibc_on_bases_in_0_1_and_random_pairs() {
    if !libm_is_glibc_fma() {
        eprintln!("skipped: the C library's powf is not glibc's FMA variant");
        return;
    }
    for &y in &EXPONENTS {
        // Every 251st f32 of [0, 1] (the cosines the equation raises).
        for bits in (0..=1f32.to_bits()).step_by(251) {
            check_libm(f32::from_bits(bits), y);
        }
    }
    let mut r = Bits(0x9e37_79b9_7f4a_7c15);
    for _ in 0..1 << 20 {
        check_libm(r.f32(), r.f32());
        // Exponents of a usual size, any base.
        check_libm(r.f32(), (r.next() % 5000) as f32 / 8.0);
    }
    for &x in &specials() {
        for &y in &specials() {
            check_libm(x, y);
        }
    }
}

/// The whole claim for the exponents of the example scenes: every f32
/// base in [0, 1], through the lanes compiled for AVX2 and FMA as the
/// rasterizer runs them, on every core. Two minutes or so on two cores in
/// a release build: `cargo test --release --lib real::powf -- --ignored`.
#[test]
#[ignore]
#[allow(unsafe_code)]
fn matches_glibc_on_every_base_in_0_1() {
    assert!(libm_is_glibc_fma(), "needs glibc's powf with FMA");
    std::thread::scope(|s| {
        for &y in &EXPONENTS {
            s.spawn(move || {
                // SAFETY: libm_is_glibc_fma checked that the CPU has both.
                #[cfg(target_arch = "x86_64")]
                unsafe {
                    every_base_on_fma(y)
                }
            });
        }
    });
}

/// Every base in [0, 1], eight at a time, against the C library's powf.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn every_base_on_fma(y: f32) {
    let last = 1f32.to_bits();
    for first in (0..=last).step_by(8) {
        let x: [f32; 8] = from_fn(|j| f32::from_bits((first + j as u32).min(last)));
        let ours = powf_lanes(x, y);
        for j in 0..8 {
            let libm = x[j].powf(y);
            if !same(ours[j], libm) {
                check_libm(x[j], y);
                panic!(
                    "lane {j} of powf_lanes({x:?}, {y}) = {}, glibc {libm}",
                    ours[j]
                );
            }
        }
    }
}

#[test]
fn is_within_an_ulp_of_the_f64_power() {
    // Independent of the C library: f64's pow is far more accurate than an
    // f32 ulp, and glibc's powf errs by at most 0.82 ulp.
    let mut r = Bits(7);
    for _ in 0..1 << 18 {
        let x = (r.next() % (1 << 24)) as f32 / (1 << 23) as f32;
        let y = (r.next() % 4000) as f32 / 16.0;
        let exact = f64::from(x).powf(f64::from(y));
        let got = powf(x, y);
        if exact < f64::from(f32::MIN_POSITIVE) || exact > f64::from(f32::MAX) {
            continue;
        }
        let ulp = f64::from(f32::from_bits((exact as f32).to_bits() + 1)) - f64::from(exact as f32);
        assert!(
            (f64::from(got) - exact).abs() <= ulp,
            "powf({x}, {y}) = {got:e}, f64 pow {exact:e}"
        );
    }
}

#[test]
fn keeps_the_special_cases_of_c99() {
    let inf = f32::INFINITY;
    // glibc's one exception: a signalling NaN gives NaN.
    for &y in specials().iter().filter(|y| !signalling(y.to_bits())) {
        assert_eq!(powf(1.0, y), 1.0, "1^{y}");
        assert_eq!(powf(y, 0.0), 1.0, "{y}^0");
        assert_eq!(powf(y, -0.0), 1.0, "{y}^-0");
    }
    assert_eq!(powf(0.0, 30.0).to_bits(), 0);
    assert_eq!(powf(-0.0, 3.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(powf(-0.0, 2.0).to_bits(), 0);
    assert_eq!(powf(0.0, -1.0), inf);
    assert_eq!(powf(-0.0, -3.0), -inf);
    assert_eq!(powf(-2.0, 3.0), -8.0);
    assert_eq!(powf(-2.0, 2.0), 4.0);
    assert!(powf(-2.0, 0.5).is_nan());
    assert_eq!(powf(0.5, inf), 0.0);
    assert_eq!(powf(2.0, inf), inf);
    assert_eq!(powf(2.0, -inf), 0.0);
    assert_eq!(powf(-1.0, inf), 1.0);
    assert_eq!(powf(inf, -2.0), 0.0);
    assert_eq!(powf(2.0, 200.0), inf);
    assert_eq!(powf(0.5, 200.0), 0.0);
    // 2^-149.5 rounds to the least subnormal, 2^-150 and below to 0.
    assert_eq!(powf(2.0, -149.0).to_bits(), 1);
    assert_eq!(powf(2.0, -151.0).to_bits(), 0);
    assert_eq!(powf(f32::from_bits(1), 1.0).to_bits(), 1);
}

#[test]
fn lanes_have_the_bits_of_one_power() {
    let mut r = Bits(11);
    let special = specials();
    let base = |r: &mut Bits| match r.next() % 4 {
        // Cosines, the equation's case.
        0 | 1 => (r.next() % (1 << 24)) as f32 / (1 << 24) as f32,
        2 => special[(r.next() % special.len() as u64) as usize],
        _ => r.f32(),
    };
    for case in 0..1 << 16 {
        let y = match case % 3 {
            0 => EXPONENTS[case % EXPONENTS.len()],
            1 => special[case % special.len()],
            _ => r.f32(),
        };
        let x4: [f32; 4] = from_fn(|_| base(&mut r));
        let x1 = [x4[0]];
        for (j, p) in powf_lanes(x4, y).iter().enumerate() {
            assert!(same(*p, powf(x4[j], y)), "lane {j} of {x4:?}^{y}");
        }
        assert!(same(powf_lanes(x1, y)[0], powf(x1[0], y)));
    }
}
