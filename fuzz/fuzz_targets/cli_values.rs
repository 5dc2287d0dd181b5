//! The command line's value parsers (Euler, quaternion, axis-angle, matrix, triples, scale,
//! center) and the lowering of a parsed rotation to its 3×4, on arbitrary strings.
//! Whatever they accept must lower to finite coefficients or a clear error.
#![no_main]

#[allow(dead_code, unreachable_pub)]
#[path = "../../src/bin/rotbatch/spec.rs"]
mod spec;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    let parsers: [fn(&str) -> Result<spec::RotationSpec, String>; 5] = [
        spec::parse_euler,
        spec::parse_quat,
        spec::parse_quat_xyzw,
        spec::parse_axis_angle,
        spec::parse_matrix,
    ];
    let _ = spec::parse_triple(s);
    let _ = spec::parse_scale(s);
    let _ = spec::parse_center(s);
    for (i, p) in parsers.iter().enumerate() {
        let Ok(rotation) = p(s) else { continue };
        for allow_affine in [false, true] {
            let t = spec::TransformSpec {
                rotation: rotation.clone(),
                translate: [1.0, -2.0, 3.0],
                scale: if i % 2 == 0 { 1.0 } else { -0.5 },
                center: [0.5, 0.5, 0.5],
                inverse: allow_affine,
                radians: i % 2 == 1,
                allow_affine,
            };
            if let Ok(m) = t.to_affine(&mut Vec::new()) {
                assert!(m.iter().all(|v| v.is_finite()), "{s:?} lowered to {m:?}");
                let _ = spec::pdal_string(&m);
            }
        }
    }
});
