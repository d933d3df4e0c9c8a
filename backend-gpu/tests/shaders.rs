//! Validates every WGSL module with naga: needs no GPU, so it runs (and
//! catches shader errors) on machines without an adapter.

use particula_gpu::shaders::modules;

#[test]
fn every_shader_parses_and_validates_with_naga() {
    assert!(!modules().is_empty());
    for m in modules() {
        let src = m.source();
        let module = match naga::front::wgsl::parse_str(&src) {
            Ok(module) => module,
            Err(e) => panic!(
                "{}.wgsl does not parse:\n{}",
                m.name,
                e.emit_to_string(&src)
            ),
        };
        let mut v = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(e) = v.validate(&module) {
            panic!(
                "{}.wgsl does not validate:\n{}",
                m.name,
                e.emit_to_string(&src)
            );
        }
        for ep in m.entry_points {
            assert!(
                module.entry_points.iter().any(|e| e.name == *ep),
                "{}.wgsl lacks entry point `{ep}`",
                m.name
            );
        }
    }
}
