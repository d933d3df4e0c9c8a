//! Writes the example scene files in `scenes/` from the standard scenes:
//! `cargo run -p particula-core --example write_scenes`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    std::fs::create_dir_all(&dir)?;
    for (name, scene) in [
        ("rope.json", particula_core::scenes::rope(20, 16)),
        ("cloth.json", particula_core::scenes::cloth(8)),
        (
            "granular_box.json",
            particula_core::scenes::granular_box(27, particula_core::GridStrategy::LinkedCells),
        ),
    ] {
        std::fs::write(dir.join(name), scene.to_json()?)?;
        println!("wrote scenes/{name}");
    }
    Ok(())
}
