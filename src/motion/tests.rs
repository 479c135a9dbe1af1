//! Motions, their reach and sweep, and composed poses.

use super::*;

fn paddle() -> Motion {
    Motion {
        translate: Some(Oscillation {
            amplitude: [0.05, 0.0, 0.0],
            period: 2.0,
            phase: 0.3,
        }),
        rotate: Some(Swing {
            axis: [0.0, 0.0, 2.0],
            center: [0.1, 0.0, 0.0],
            amplitude: 10.0,
            period: 1.0,
            phase: 0.0,
        }),
        ..Motion::default()
    }
}

#[test]
fn the_scene_placement_is_the_pose_at_zero() {
    let p = paddle().pose(0.0);
    let x0 = Vec3::new(0.3, 0.2, 0.1);
    assert!((p.place(x0) - x0).length() < 1e-7);
    assert!((p.to_body(p.place(x0)) - x0).length() < 1e-7);
}

/// The velocity is the time derivative of the placement (central differences).
#[test]
fn velocity_is_the_rate_of_the_placement() {
    let m = paddle();
    let x0 = Vec3::new(0.3, 0.2, 0.1);
    for t in [0.1, 0.37, 0.8] {
        let h = 1e-4;
        let rate = (m.pose(t + h).place(x0) - m.pose(t - h).place(x0)) / (2.0 * h as f32);
        let v = m.pose(t).velocity_at(m.pose(t).place(x0));
        assert!(
            (rate - v).length() < 1e-3 * v.length().max(0.01),
            "{rate} vs {v} at {t}"
        );
    }
}

/// With `cycles` the motion stops after that many periods and holds its pose at rest.
#[test]
fn cycles_end_the_motion_and_hold_the_pose() {
    let m = Motion {
        cycles: Some(1.5),
        ..paddle()
    };
    let x0 = Vec3::new(0.3, 0.2, 0.1);
    // Translation period 2 s (stops at 3 s), swing period 1 s (stops at 1.5 s).
    let (a, b) = (m.pose(3.0), m.pose(7.0));
    assert_eq!(a.place(x0), b.place(x0));
    assert_eq!((b.velocity, b.spin), (Vec3::ZERO, Vec3::ZERO));
    assert!(m.pose(2.0).velocity != Vec3::ZERO && m.pose(2.0).spin == Vec3::ZERO);
}

/// A keyframed path: linear between rows, its velocities the segment's rates, held after
/// the last row.
#[test]
fn a_path_moves_linearly_between_keyframes() {
    let m = Motion {
        keyframes: vec![
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 0.1, 0.0, 0.0, 0.0, 0.0, 90.0],
        ],
        path: Some("in memory".into()),
        pivot: [0.0, 0.0, 0.0],
        ..Motion::default()
    };
    let p = m.pose(0.5);
    assert!((p.offset - Vec3::new(0.05, 0.0, 0.0)).length() < 1e-6);
    let x = p.rotation * Vec3::X;
    assert!(
        (x - Vec3::new(0.5f32.sqrt(), 0.5f32.sqrt(), 0.0)).length() < 1e-6,
        "{x}"
    );
    assert!((p.velocity - Vec3::new(0.1, 0.0, 0.0)).length() < 1e-5);
    assert!(
        (p.spin - Vec3::new(0.0, 0.0, std::f32::consts::FRAC_PI_2)).length() < 1e-4,
        "{}",
        p.spin
    );
    let end = m.pose(3.0);
    assert_eq!((end.velocity, end.spin), (Vec3::ZERO, Vec3::ZERO));
    assert!((end.offset - Vec3::new(0.1, 0.0, 0.0)).length() < 1e-6);
}

#[test]
fn reach_spans_the_stroke() {
    let (lo, hi) = paddle().reach();
    let s = 0.3f64.sin();
    assert!((hi[0] - 0.05 * (1.0 - s)).abs() < 1e-12 && (lo[0] - 0.05 * (1.0 + s)).abs() < 1e-12);
    assert_eq!((lo[1], hi[1]), (0.0, 0.0));
}

/// A tank pitching, and pitching while it surges: no corner of its box gets farther from
/// where it started than `sweep_length`, which the pitching one's farthest corner comes
/// within 1 % of (the chord against the arc); the step's end frame of a point fixed in the
/// tank is where it was placed, to first order.
#[test]
fn a_turning_box_stays_within_its_sweep() {
    let mut m = Motion {
        translate: Some(Oscillation {
            amplitude: [0.02, 0.0, 0.0],
            period: 0.5,
            phase: 0.0,
        }),
        rotate: Some(Swing {
            axis: [0.0, 0.0, 1.0],
            center: [0.2, 0.0, 0.02],
            amplitude: 8.0,
            period: 0.5,
            phase: 0.0,
        }),
        ..Motion::default()
    };
    let (lo, hi) = ([-0.05, -0.05, -0.05], [0.45, 0.3, 0.09]);
    let farthest = |m: &Motion| {
        let mut most = 0.0f64;
        for k in 0..=1000 {
            let pose = m.pose(k as f64 * 5e-4);
            for c in 0..8 {
                let pick = |a: usize| if c >> a & 1 == 0 { lo[a] } else { hi[a] };
                let x0 = glam::DVec3::new(pick(0), pick(1), pick(2)).as_vec3();
                most = most.max((pose.place(x0) - x0).length() as f64);
            }
        }
        most
    };
    let (most, bound) = (farthest(&m), m.sweep_length(lo, hi));
    assert!(most <= bound, "{most} against {bound}");
    let surge = m.translate.take();
    let (most, bound) = (farthest(&m), m.sweep_length(lo, hi));
    assert!(
        most <= bound && most > 0.99 * bound,
        "{most} against {bound}"
    );
    m.translate = surge;
    let (pose, dt) = (m.pose(0.1), 1e-3);
    let x0 = Vec3::new(0.4, 0.2, 0.0);
    let later = m.pose(0.1 + dt as f64).place(x0);
    assert!((pose.to_step_end(later, dt) - x0).length() < 1e-5);
    assert!((pose.from_step_end(x0, dt) - later).length() < 1e-5);
}

/// A swinging paddle given in the frame of a tank that pitches and surges: its points are
/// where placing them in the paddle's pose and then the tank's puts them, and they move at
/// the rate the composite pose changes by (a central difference of 0.1 ms).
#[test]
fn a_motion_in_a_moving_frame_composes() {
    let tank = Motion {
        translate: Some(Oscillation {
            amplitude: [0.02, 0.01, 0.0],
            period: 0.7,
            phase: 0.3,
        }),
        rotate: Some(Swing {
            axis: [0.0, 0.0, 1.0],
            center: [0.2, 0.0, 0.02],
            amplitude: 6.0,
            period: 0.9,
            phase: 0.0,
        }),
        ..Motion::default()
    };
    let paddle = Motion {
        frame: Some(Box::new(tank.clone())),
        ..paddle()
    };
    let x0 = Vec3::new(0.07, 0.2, 0.1);
    let t = 0.37;
    let inner = Motion {
        frame: None,
        ..paddle.clone()
    };
    let (p, direct) = (paddle.pose(t), tank.pose(t).place(inner.pose(t).place(x0)));
    assert!(
        (p.place(x0) - direct).length() < 1e-6,
        "{} against {direct}",
        p.place(x0)
    );
    let h = 1e-4;
    let rate = (paddle.pose(t + h).place(x0) - paddle.pose(t - h).place(x0)) / (2.0 * h as f32);
    let v = p.velocity_at(p.place(x0));
    assert!(
        (v - rate).length() < 1e-3 * rate.length(),
        "{v} against {rate}"
    );
}
