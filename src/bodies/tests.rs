//! The rigid body's step and its contacts.

use super::*;

/// A free box keeps its momentum and angular momentum and its quaternion stays unit; under
/// gravity alone it falls g t²/2 (to the step's first order) and comes to rest on the floor.
#[test]
fn a_box_spins_freely_falls_and_rests_on_the_floor() {
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    assert!((b.mass - 500.0 * 0.2 * 0.05 * 0.1).abs() < 1e-12);
    b.state.angular_momentum = [0.01, 0.02, -0.005];
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    for _ in 0..1000 {
        b.advance(
            1e-3,
            DVec3::ZERO,
            DVec3::ZERO,
            DVec3::ZERO,
            lo,
            hi,
            Fixed::default(),
        );
    }
    assert_eq!(b.state.angular_momentum, [0.01, 0.02, -0.005]);
    assert_eq!(b.state.velocity, [0.0; 3]);
    assert!((b.orientation().length() - 1.0).abs() < 1e-12);
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    let g = DVec3::new(0.0, -9.81, 0.0);
    for _ in 0..100 {
        b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, Fixed::default());
    }
    let fall = 0.525 - b.state.position[1];
    assert!(
        (fall - 0.5 * 9.81 * 0.1 * 0.1).abs() < 0.01 * fall,
        "{fall}"
    );
    for _ in 0..2000 {
        b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, Fixed::default());
    }
    assert!((b.state.position[1] - 0.025).abs() < 1e-9, "{:?}", b.state);
    assert!(d3(b.state.velocity).length() < 1e-9);
    // A fixed box under it holds it the same way.
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    let shelf = [(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.3, 1.0))];
    let fixed = Fixed {
        boxes: &shelf,
        fields: &[],
        walls: None,
    };
    for _ in 0..2000 {
        b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, fixed);
    }
    assert!((b.state.position[1] - 0.325).abs() < 1e-6, "{:?}", b.state);
}

/// In a tank turned 10° about z (a moving domain's walls, `Fixed::walls`), a dropped box
/// lands on the tilted floor, slides down it (the contact is frictionless) and comes to
/// rest in the lower corner, lying flat on the floor: in the tank's frame at the corner by
/// its half sizes, turned with the tank.
#[test]
fn a_box_in_a_turned_tank_rests_in_its_lower_corner() {
    let turn = glam::Mat3::from_rotation_z(10f32.to_radians());
    let tank = Pose {
        rotation: turn,
        center: Vec3::new(0.5, 0.0, 0.5),
        offset: Vec3::ZERO,
        velocity: Vec3::ZERO,
        spin: Vec3::ZERO,
    };
    let fixed = Fixed {
        walls: Some(WallFrame::of(&tank)),
        ..Fixed::default()
    };
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    let (lo, hi, g) = (DVec3::ZERO, DVec3::ONE, DVec3::new(0.0, -9.81, 0.0));
    for _ in 0..4000 {
        b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, fixed);
    }
    // Within the contact's touching distance, 10⁻³ of the box's 0.1 m (its corners rest
    // up to that far off a plane), and the turn that allows across its 0.1 m depth.
    let at = tank.to_body(d3(b.state.position).as_vec3());
    let lying = b.orientation() * DQuat::from_mat3(&turn.as_dmat3()).conjugate();
    assert!(
        (at - Vec3::new(0.1, 0.025, 0.45)).length() < 1e-4,
        "{at} in the tank's frame, {:?}",
        b.state
    );
    assert!(lying.angle_between(DQuat::IDENTITY) < 1e-3, "{lying}");
    assert!(d3(b.state.velocity).length() < 1e-5, "{:?}", b.state);
}

/// A box pushed sideways along the floor into a wall (gravity 10° off the vertical) comes
/// to rest in the corner. One impulse at the touching corners' centre left it rocking from
/// corner to corner at 1.4 cm/s; the impulses at each corner stop it.
#[test]
fn a_box_pressed_into_a_corner_comes_to_rest() {
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    let a = 10f64.to_radians();
    let g = 9.81 * DVec3::new(-a.sin(), -a.cos(), 0.0);
    for _ in 0..4000 {
        b.advance(
            1e-3,
            DVec3::ZERO,
            DVec3::ZERO,
            g,
            DVec3::ZERO,
            DVec3::ONE,
            Fixed::default(),
        );
    }
    let at = d3(b.state.position);
    assert!(
        (at - DVec3::new(0.1, 0.025, 0.45)).length() < 1e-8,
        "{:?}",
        b.state
    );
    assert!(d3(b.state.velocity).length() < 1e-9, "{:?}", b.state);
    assert!(b.orientation().angle_between(DQuat::IDENTITY) < 1e-9);
}

/// An obstacle riding with a turned tank (a shelf in its frame, `Fixed::boxes` with
/// `Fixed::walls`) holds a box dropped on it as the floor does: at rest on its top, turned with
/// the tank, within the contact's 10⁻³ of the box's size.
#[test]
fn a_shelf_riding_with_a_turned_tank_holds_a_box() {
    let turn = glam::Mat3::from_rotation_z(10f32.to_radians());
    let tank = Pose {
        rotation: turn,
        center: Vec3::new(0.5, 0.0, 0.5),
        offset: Vec3::new(0.0, 0.02, 0.0),
        velocity: Vec3::ZERO,
        spin: Vec3::ZERO,
    };
    let shelf = [(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.3, 1.0))];
    let fixed = Fixed {
        boxes: &shelf,
        fields: &[],
        walls: Some(WallFrame::of(&tank)),
    };
    let mut b = RigidBody::solid_box("b", [0.4, 0.5, 0.4], [0.6, 0.55, 0.5], 500.0, [0.0; 3]);
    let (lo, hi, g) = (DVec3::ZERO, DVec3::ONE, DVec3::new(0.0, -9.81, 0.0));
    for _ in 0..4000 {
        b.advance(1e-3, DVec3::ZERO, DVec3::ZERO, g, lo, hi, fixed);
    }
    let at = tank.to_body(d3(b.state.position).as_vec3());
    assert!(
        (at - Vec3::new(0.1, 0.325, 0.45)).length() < 1e-4,
        "{at} in the tank's frame, {:?}",
        b.state
    );
    let lying = b.orientation() * DQuat::from_mat3(&turn.as_dmat3()).conjugate();
    assert!(lying.angle_between(DQuat::IDENTITY) < 1e-3, "{lying}");
}
