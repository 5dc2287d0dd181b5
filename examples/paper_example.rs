//! Section 4 of the paper: B(200, 0, 0) and C(100, 100, 0) turned by γ = 10.02895° about z,
//! by the matrix method (eq. 3) and by the quaternion operator (eqs. 20 and 26).
//!
//! Run with `cargo run --example paper_example`.

use glam::DVec3;
use rotbatch::rotation::matrix;
use rotbatch::{DRotation, EulerSeq};

fn main() -> Result<(), rotbatch::Error> {
    let gamma_deg = 10.02895_f64;
    let gamma = gamma_deg.to_radians();
    let points = [("B", DVec3::new(200.0, 0.0, 0.0)), ("C", DVec3::new(100.0, 100.0, 0.0))];

    println!(
        "Rotation by γ = {gamma_deg}° about z (cos γ = {:.6}, sin γ = {:.6})",
        gamma.cos(),
        gamma.sin()
    );
    println!();

    // Matrix method: the 3×3 block of eq. (3), p′ = Rz(γ)·p.
    let rz = matrix::drot_z(gamma);
    // Quaternion operator about z, eq. (20): q = cos(γ/2) + k·sin(γ/2), p′ = q·p·q̄.
    let qz = DRotation::from_rotation_z(gamma);
    // General operator, eq. (26), with a, b, c, d of eq. (25) for α = β = 0: the paper's
    // T = Rz(γ)·Ry(β)·Rx(α) is the intrinsic sequence "ZYX" with angles (γ, β, α).
    let zyx: EulerSeq = "ZYX".parse()?;
    let general = DRotation::from_euler(zyx, [gamma, 0.0, 0.0])?;
    let [d, a, b, c] = general.to_quat_coeffs();
    println!("eq. (25): a = {a:.6}, b = {b:.6}, c = {c:.6}, d = {d:.6}");
    println!();

    println!("Active rotation (the points move; right-handed; what eqs. 3, 20 and 26 compute):");
    for (name, p) in points {
        let by_matrix = rz * p;
        let by_quat = qz.transform_point3(p);
        let by_general = general.transform_point3(p);
        println!("  {name} = {}", fmt(p));
        println!("    matrix, eq. (3):      {}", fmt(by_matrix));
        println!("    quaternion, eq. (20): {}", fmt(by_quat));
        println!("    general, eq. (26):    {}", fmt(by_general));
    }
    println!();

    println!("Passive rotation (the frame turns by γ, the points stay; the inverse rotation):");
    for (name, p) in points {
        println!("  {name} = {} -> {}", fmt(p), fmt(qz.inverse().transform_point3(p)));
    }
    println!();

    println!("The paper prints (Figs. 5 and 6):");
    println!("  B' = (196.944, -34.8292, 0)   C' = (81.0574, -115.887, 0)");
    println!();
    println!(
        "Its own eq. (3) is the active, right-handed rotation and gives y' = +34.829 for B and\n\
         +115.887 for C. The printed B' equals the passive (frame) rotation; the printed C'\n\
         matches neither the active result (81.057, 115.887) nor the passive one\n\
         (115.887, 81.057). Both printed values are the active result with the sign of y'\n\
         flipped, which for B (on the x axis) happens to coincide with the passive rotation.\n\
         This crate computes active rotations; use `inverse()` for the passive reading."
    );
    Ok(())
}

fn fmt(p: DVec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", p.x, p.y, p.z)
}
