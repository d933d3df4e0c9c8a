//! The solver origin (docs/MODEL.md §7.1): chosen so that offsets are exact
//! in f64 and small, zero near the world's origin, and invisible in what a
//! backend reports.

use glam::DVec3;
use particula_core::plan::{scene_origin, ORIGIN_SHIFT_EXTENTS};
use particula_core::scene::{Collider, ConvertPrecision, GuideShape};
use particula_core::state::State;
use particula_core::SceneBuilder;

#[test]
fn near_the_origin_nothing_moves() {
    // A 12 m box from 0 to 12: centre 6 m, within 8 extents.
    let p = [DVec3::ZERO, DVec3::splat(12.0)];
    assert_eq!(scene_origin(&p, 0.5), DVec3::ZERO);
    // Centre exactly 8 extents out: still zero; a little further: shifted.
    let e = 1.0;
    let at = |c: f64| [DVec3::new(c - 0.5, 0.0, 0.0), DVec3::new(c + 0.5, 0.0, 0.0)];
    assert_eq!(
        scene_origin(&at(ORIGIN_SHIFT_EXTENTS * e), 0.1),
        DVec3::ZERO
    );
    assert_ne!(
        scene_origin(&at(ORIGIN_SHIFT_EXTENTS * e + 1.0), 0.1),
        DVec3::ZERO
    );
    assert_eq!(scene_origin(&[], 1.0), DVec3::ZERO);
}

#[test]
fn far_scenes_get_exact_small_offsets() {
    for far in [1e6, 1e7, 3.3e12] {
        let p: Vec<DVec3> = (0..5)
            .map(|k| {
                DVec3::new(
                    far + 0.37 * k as f64,
                    -far + 0.1,
                    far * 0.5 - 1.3 * k as f64,
                )
            })
            .collect();
        let o = scene_origin(&p, 0.25);
        let extent = 1.3 * 4.0;
        for x in &p {
            let off = *x - o;
            // Exact: adding the origin back gives the position bit for bit.
            assert_eq!(off + o, *x, "far {far}");
            // Small: within 1.5 extents in every coordinate.
            assert!(off.abs().max_element() <= 1.5 * extent, "far {far}: {off}");
        }
        // Degraded: the world's origin leaves offsets of `far`.
        assert!((p[0] - DVec3::ZERO).abs().max_element() > 1e5);
    }
}

#[test]
fn shapes_are_the_same_sets_relative_to_the_origin() {
    let o = DVec3::new(1e6, 2e6, -1e6);
    let n = DVec3::new(0.0, 1.0, 0.0);
    // A ground plane through a point 3e6 m away laterally.
    let plane = Collider::Plane {
        point: DVec3::new(4e6, 2e6 - 5.0, 7e6),
        normal: n,
    };
    let Collider::Plane { point, .. } =
        ConvertPrecision::<Collider<glam::Vec3>>::convert_from(&plane, o)
    else {
        unreachable!()
    };
    // The plane 5 m below the origin, its reference point the nearest one.
    assert_eq!(point, glam::Vec3::new(0.0, -5.0, 0.0));
    let line = GuideShape::Line {
        point: DVec3::new(1e6 + 7e5, 2e6 + 1.0, -1e6),
        direction: DVec3::X,
    };
    let GuideShape::Line { point, direction } =
        ConvertPrecision::<GuideShape<glam::Vec3>>::convert_from(&line, o)
    else {
        unreachable!()
    };
    assert_eq!(
        (point, direction),
        (glam::Vec3::new(0.0, 1.0, 0.0), glam::Vec3::X)
    );
}

#[test]
fn the_state_holds_offsets_and_reads_give_positions() {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(1e7, 1e7, -1e7), 0.1, 1.0);
    b.particle(DVec3::new(1e7 + 0.75, 1e7, -1e7), 0.1, 1.0);
    let plan = b.build().validate().unwrap();
    assert_ne!(plan.origin(), DVec3::ZERO);
    let st = State::<f32>::new(&plan);
    assert!(st.x.iter().all(|x| x.abs().max_element() <= 1.5));
    let mut out = vec![DVec3::ZERO; 2];
    st.read(false, particula_core::cells::Slots::default(), &mut out);
    // 0.75 and 0 are exact in f32, so the read is the position bit for bit.
    assert_eq!(out, plan.scene().particles.positions);
}
