//! The small models bundled in the project's `data/` read with the right counts.

mod common;

use pss_io::read;

#[test]
fn bundled_bunny_is_binary_with_confidence_and_intensity() {
    let l = read::<f32>(&common::bundled_data().join("bunny.ply")).unwrap();
    assert_eq!(l.info.encoding, "binary_little_endian");
    assert_eq!(
        (l.model.points.len(), l.model.faces.len()),
        (35_947, 69_451)
    );
    assert!(l.model.points.confidence().is_some());
    assert!(l.model.points.scalar("intensity").is_some());
    // Identical to the shared ascii original, where that is present.
    if let Some(shared) = common::shared_data() {
        let original = read::<f32>(&shared.join("bunny/bun_zipper.ply")).unwrap();
        assert_eq!(original.model, l.model);
    }
}

#[test]
fn bundled_fandisk() {
    let l = read::<f64>(&common::bundled_data().join("fandisk.off")).unwrap();
    assert_eq!((l.model.points.len(), l.model.faces.len()), (6_475, 12_946));
}
