//! Prints how fast drape writes VTU frames and writes and reads OBJ files (a benchmark, not a test).
//!
//! ```text
//! cargo run --release -p drape-mesh --example io_throughput -- [CELLS_PER_SIDE] [OUTDIR]
//! ```
//!
//! Builds a `CELLS x CELLS` grid (default 256), then times one VTU frame with three vector point fields
//! and one scalar cell field, one OBJ write with UV and one OBJ read, and prints sizes and rates; then
//! the same OBJ write and read with a UV seam along the middle column of vertices (the right half's
//! pattern moved 0.1 to the right, so those vertices have two UVs: per-corner `f v/vt`), and the bytes the
//! UV takes in memory either way.

use std::path::PathBuf;
use std::time::Instant;

use drape_mesh::io::{Field, VtuFrame, read_obj, write_obj};
use drape_mesh::{Grid, UvMap};
use nalgebra::Vector3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let cells: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(256);
    let dir = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    std::fs::create_dir_all(&dir)?;

    let t = Instant::now();
    let mesh = Grid::new([cells, cells], [1.0, 1.0]).build()?;
    let build = t.elapsed().as_secs_f64();
    let (n, m) = (mesh.num_vertices(), mesh.num_triangles());
    println!(
        "grid {cells} x {cells}: {n} vertices, {m} triangles, built and validated in {build:.3} s"
    );

    let u: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .map(|p| Vector3::new((7.0 * p.x).sin(), p.x * p.y / 3.0, (p.y + 0.1).ln()) * 1e-3)
        .collect();
    let x: Vec<Vector3<f64>> = mesh
        .positions()
        .iter()
        .zip(&u)
        .map(|(p, d)| p + d)
        .collect();
    let area: Vec<f64> = (0..m).map(|t| mesh.triangle_area(t)).collect();

    let vtu = dir.join("io_throughput.vtu");
    let t = Instant::now();
    VtuFrame::from_mesh(&mesh, &x)
        .point_field(Field::vector("displacement", &u))
        .point_field(Field::vector("velocity", &u))
        .point_field(Field::vector("force", &u))
        .cell_field(Field::scalar("area", &area))
        .write(&vtu)?;
    report(
        "VTU write (points + 3 vector fields + 1 cell field)",
        &vtu,
        t,
    )?;

    let obj = dir.join("io_throughput.obj");
    let t = Instant::now();
    write_obj(&obj, &mesh, &x)?;
    report("OBJ write (v, vt, f)", &obj, t)?;

    let t = Instant::now();
    let back = read_obj(&obj)?;
    report("OBJ read + mesh validation", &obj, t)?;
    assert_eq!(back.mesh.positions(), &x[..], "exact round trip");

    // The same grid with a UV seam down the middle: triangles right of x = 1/2 take their corners' UV
    // from a copy moved 0.1 to the right, so the vertices on x = 1/2 have two UVs.
    let uv = mesh.uv().ok_or("a grid has UV")?.to_vec();
    let coords: Vec<_> = uv
        .iter()
        .copied()
        .chain(uv.iter().map(|p| p + nalgebra::Vector2::new(0.1, 0.0)))
        .collect();
    let corners = mesh
        .triangles()
        .iter()
        .map(|tri| {
            let right = tri
                .iter()
                .any(|&v| mesh.positions()[v as usize].x > 0.5 + 1e-12);
            tri.map(|v| if right { v + n as u32 } else { v })
        })
        .collect();
    let seamed = mesh.with_uv_map(Some(UvMap::per_corner(coords, corners)))?;
    assert!(seamed.has_uv_seams());
    let obj = dir.join("io_throughput_seamed.obj");
    let t = Instant::now();
    write_obj(&obj, &seamed, &x)?;
    report("OBJ write with a UV seam (v, distinct vt, f v/vt)", &obj, t)?;
    let t = Instant::now();
    let back = read_obj(&obj)?;
    report("OBJ read + mesh validation, seamed", &obj, t)?;
    assert!(back.mesh.has_uv_seams());
    assert!(
        (0..m).all(|t| back.mesh.triangle_uv(t) == seamed.triangle_uv(t)),
        "exact UV round trip"
    );
    let bytes = |mesh: &drape_mesh::TriMesh| {
        let map = mesh.uv_map().map_or((0, 0), |u| {
            (u.coords().len(), u.corners().map_or(0, <[_]>::len))
        });
        map.0 * 16 + map.1 * 12
    };
    println!(
        "UV in memory: per vertex {} bytes ({:.1} per vertex); read back from the seamed file {} bytes ({:.1} per vertex)",
        bytes(&mesh),
        bytes(&mesh) as f64 / n as f64,
        bytes(&back.mesh),
        bytes(&back.mesh) as f64 / n as f64
    );

    std::fs::remove_file(vtu)?;
    std::fs::remove_file(obj)?;
    std::fs::remove_file(dir.join("io_throughput.obj"))?;
    Ok(())
}

fn report(what: &str, path: &std::path::Path, t: Instant) -> std::io::Result<()> {
    let s = t.elapsed().as_secs_f64();
    let mb = std::fs::metadata(path)?.len() as f64 / 1e6;
    println!("{what}: {mb:.1} MB in {s:.3} s ({:.0} MB/s)", mb / s);
    Ok(())
}
