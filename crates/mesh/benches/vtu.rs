//! What one VTU frame costs in each format: a `CELLS x CELLS` grid (256^2 and 1000^2 cells, two
//! triangles per cell) with the positions and two vector point fields (displacement and velocity), the
//! frame a run writes with `fields = ["displacement", "velocity"]`. For each format it prints the file
//! size per vertex, the time per vertex to encode the frame into memory (`VtuFrame::write_xml` into a
//! `Vec`), and the time per vertex of `VtuFrame::write` (validation, encoding, the atomic write with
//! its fsync and rename) into cargo's target scratch directory; each the median of several repeats.
//! Plain harness: `cargo bench -p drape-mesh --bench vtu`.

use std::path::PathBuf;
use std::time::Instant;

use drape_mesh::Grid;
use drape_mesh::io::{Field, VtuFormat, VtuFrame};
use nalgebra::Vector3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-vtu");
    std::fs::create_dir_all(&dir)?;
    println!(
        "cells      vertices  format       bytes/vertex  encode ns/vertex  write ns/vertex  file MB"
    );
    for (cells, repeats) in [(256usize, 7usize), (1000, 3)] {
        let mesh = Grid::new([cells, cells], [1.0, 1.0]).build()?;
        let n = mesh.num_vertices();
        // A smooth displacement and velocity whose values have full mantissas (as a run's have).
        let u: Vec<Vector3<f64>> = mesh
            .positions()
            .iter()
            .map(|p| {
                Vector3::new(
                    1e-3 * (7.0 * p.x).sin(),
                    1e-3 * p.x * p.y / 3.0,
                    -0.1 * (p.y + 0.1).ln() * p.x,
                )
            })
            .collect();
        let v: Vec<Vector3<f64>> = u
            .iter()
            .map(|d| d * 60.0 + Vector3::new(0.0, 0.0, -0.163))
            .collect();
        let x: Vec<Vector3<f64>> = mesh
            .positions()
            .iter()
            .zip(&u)
            .map(|(p, d)| p + d)
            .collect();
        for format in [VtuFormat::Ascii, VtuFormat::Binary, VtuFormat::BinaryZlib] {
            let frame = VtuFrame::from_mesh(&mesh, &x)
                .point_field(Field::vector("displacement", &u))
                .point_field(Field::vector("velocity", &v))
                .format(format);
            let mut buffer = Vec::new();
            let mut encode = Vec::new();
            for _ in 0..repeats {
                buffer.clear();
                let t = Instant::now();
                frame.write_xml(&mut buffer)?;
                encode.push(t.elapsed().as_secs_f64());
            }
            let path = dir.join(format!("frame-{cells}-{}.vtu", format.name()));
            let mut write = Vec::new();
            for _ in 0..repeats {
                let t = Instant::now();
                frame.write(&path)?;
                write.push(t.elapsed().as_secs_f64());
            }
            let bytes = std::fs::metadata(&path)?.len() as usize;
            assert_eq!(bytes, buffer.len(), "the file is what write_xml encodes");
            std::fs::remove_file(&path)?;
            println!(
                "{:<10} {n:<9} {:<12} {:>12.1}  {:>16.1}  {:>15.1}  {:>7.1}",
                format!("{cells}^2"),
                format.name(),
                bytes as f64 / n as f64,
                median(encode) * 1e9 / n as f64,
                median(write) * 1e9 / n as f64,
                bytes as f64 / 1e6,
            );
        }
    }
    Ok(())
}
