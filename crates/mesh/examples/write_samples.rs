//! Writes sample files for the meshio read-back check (`validation/tests/test_meshio_roundtrip.py`),
//! with a JSON reference of every number in them; or reads an OBJ file with drape's reader and prints it.
//!
//! ```text
//! cargo run --release -p drape-mesh --example write_samples -- OUTDIR
//! cargo run --release -p drape-mesh --example write_samples -- --read-obj FILE
//! cargo run --release -p drape-mesh --example write_samples -- --copy-obj IN OUT
//! ```
//!
//! `OUTDIR` receives `grid.vtu` (a displaced grid with point fields displacement, velocity, force and
//! cell fields area, normal, awkward; in the default format, binary), the same frame once in each
//! format as `grid-ascii.vtu`, `grid-binary.vtu` and `grid-binary-zlib.vtu`, `series.pvd` with three
//! frames in `series/`, `grid.obj` with UV, and `reference.json` with the exact values (every `f64` in
//! shortest round-trip form, so that `json.load` in Python gives the same bits).
//!
//! `--read-obj` prints `vertices N`, `triangles M`, `uv yes|no`, `seams yes|no`, then one `v x y z`
//! per vertex, one `vt u v` per vertex if there is UV without seams, one `f a b c` per triangle
//! (0-based ids) and, if there is UV (seams or not), one `ft u0 v0 u1 v1 u2 v2` per triangle (its
//! corners' UVs); or the error message on standard error with exit status 1. `--copy-obj` reads `IN`
//! with drape's reader and writes it to `OUT` with drape's writer (per-corner `f v/vt` on a seamed mesh).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use drape_mesh::io::{Field, PvdIndex, VtuFormat, VtuFrame, read_obj, write_obj};
use drape_mesh::{Diagonal, Grid, TriMesh};
use nalgebra::{Vector2, Vector3};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.as_slice() {
        [flag, file] if flag == "--read-obj" => print_obj(Path::new(file)),
        [flag, input, output] if flag == "--copy-obj" => read_obj(input)
            .map_err(Into::into)
            .and_then(|o| write_obj(output, &o.mesh, o.mesh.positions()).map_err(Into::into)),
        [dir] if !dir.starts_with('-') => write_samples(&PathBuf::from(dir)),
        _ => Err(
            "usage: write_samples OUTDIR | write_samples --read-obj FILE | write_samples --copy-obj IN OUT"
                .into(),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("write_samples: {e}");
            ExitCode::FAILURE
        }
    }
}

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn print_obj(file: &Path) -> Result<()> {
    let obj = read_obj(file)?;
    let mesh = &obj.mesh;
    let mut out = String::new();
    writeln!(out, "vertices {}", mesh.num_vertices())?;
    writeln!(out, "triangles {}", mesh.num_triangles())?;
    let yes = |b: bool| if b { "yes" } else { "no" };
    writeln!(out, "uv {}", yes(mesh.has_uv()))?;
    writeln!(out, "seams {}", yes(mesh.has_uv_seams()))?;
    for p in mesh.positions() {
        writeln!(out, "v {:e} {:e} {:e}", p.x, p.y, p.z)?;
    }
    for t in mesh.uv().unwrap_or(&[]) {
        writeln!(out, "vt {:e} {:e}", t.x, t.y)?;
    }
    for [a, b, c] in mesh.triangles() {
        writeln!(out, "f {a} {b} {c}")?;
    }
    for t in 0..mesh.num_triangles() {
        if let Some([p, q, r]) = mesh.triangle_uv(t) {
            writeln!(
                out,
                "ft {:e} {:e} {:e} {:e} {:e} {:e}",
                p.x, p.y, q.x, q.y, r.x, r.y
            )?;
        }
    }
    print!("{out}");
    Ok(())
}

/// A smooth, non-trivial displacement of the rest point `p` at time factor `s` (values that are not
/// short decimals, so a lossy writer would show).
fn displacement(p: &Vector3<f64>, s: f64) -> Vector3<f64> {
    Vector3::new(
        0.01 * (3.0 * p.x).sin() * s,
        -0.02 * (2.0 * p.y).cos() * p.x * s,
        0.05 * p.x * p.y * s + 1e-9 * s,
    )
}

/// The fields of one frame: positions, displacement, velocity, force, per-cell area and normal.
struct FrameData {
    x: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    f: Vec<Vector3<f64>>,
    area: Vec<f64>,
    normal: Vec<Vector3<f64>>,
    /// Per cell: doubles a lossy writer or reader would change (signed zero, the smallest subnormal,
    /// the extremes), cycled.
    awkward: Vec<f64>,
}

const AWKWARD: [f64; 10] = [
    -0.0,
    f64::from_bits(1),
    -f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    0.1,
    1.0 / 3.0,
    std::f64::consts::PI * 1e-300,
    6.02214076e23,
    1.0 + f64::EPSILON,
];

fn frame_data(mesh: &TriMesh, s: f64) -> FrameData {
    let rest = mesh.positions();
    let u: Vec<Vector3<f64>> = rest.iter().map(|p| displacement(p, s)).collect();
    let x: Vec<Vector3<f64>> = rest.iter().zip(&u).map(|(p, d)| p + d).collect();
    // Velocity and force: anything smooth and of a different magnitude.
    let v = rest.iter().map(|p| displacement(p, 1.0) / 0.01).collect();
    let f = u
        .iter()
        .map(|d| -1.0e3 * d + Vector3::new(0.0, 0.0, -9.81e-3))
        .collect();
    let mut area = Vec::with_capacity(mesh.num_triangles());
    let mut normal = Vec::with_capacity(mesh.num_triangles());
    for tri in mesh.triangles() {
        let [a, b, c] = tri.map(|i| x[i as usize]);
        let n = (b - a).cross(&(c - a));
        area.push(n.norm() / 2.0);
        normal.push(n.normalize());
    }
    let awkward = AWKWARD
        .iter()
        .copied()
        .cycle()
        .take(mesh.num_triangles())
        .collect();
    FrameData {
        x,
        u,
        v,
        f,
        area,
        normal,
        awkward,
    }
}

fn vtu_frame<'a>(mesh: &'a TriMesh, d: &'a FrameData) -> VtuFrame<'a> {
    VtuFrame::from_mesh(mesh, &d.x)
        .point_field(Field::vector("displacement", &d.u))
        .point_field(Field::vector("velocity", &d.v))
        .point_field(Field::vector("force", &d.f))
        .cell_field(Field::scalar("area", &d.area))
        .cell_field(Field::vector("normal", &d.normal))
        .cell_field(Field::scalar("awkward", &d.awkward))
}

// Hand-formatted JSON: every f64 with `{:e}`, which is valid JSON and round-trips exactly.

fn json_vec3(v: &[Vector3<f64>]) -> String {
    let rows: Vec<String> = v
        .iter()
        .map(|p| format!("[{:e}, {:e}, {:e}]", p.x, p.y, p.z))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn json_vec2(v: &[Vector2<f64>]) -> String {
    let rows: Vec<String> = v
        .iter()
        .map(|p| format!("[{:e}, {:e}]", p.x, p.y))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn json_scalars(v: &[f64]) -> String {
    let rows: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", rows.join(", "))
}

fn json_triangles(t: &[[u32; 3]]) -> String {
    let rows: Vec<String> = t
        .iter()
        .map(|[a, b, c]| format!("[{a}, {b}, {c}]"))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn json_frame(d: &FrameData) -> String {
    format!(
        "\"points\": {},\n    \"point_data\": {{\"displacement\": {}, \"velocity\": {}, \"force\": {}}},\n    \
         \"cell_data\": {{\"area\": {}, \"normal\": {}, \"awkward\": {}}}",
        json_vec3(&d.x),
        json_vec3(&d.u),
        json_vec3(&d.v),
        json_vec3(&d.f),
        json_scalars(&d.area),
        json_vec3(&d.normal),
        json_scalars(&d.awkward)
    )
}

fn write_samples(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let mesh = Grid::new([6, 4], [1.2, 0.8])
        .diagonal(Diagonal::Alternating)
        .build()?;
    let tris = json_triangles(mesh.triangles());

    // One frame.
    let d = frame_data(&mesh, 1.0);
    vtu_frame(&mesh, &d).write(dir.join("grid.vtu"))?;
    let mut formats = Vec::new();
    for format in [VtuFormat::Ascii, VtuFormat::Binary, VtuFormat::BinaryZlib] {
        let file = format!("grid-{}.vtu", format.name());
        vtu_frame(&mesh, &d).format(format).write(dir.join(&file))?;
        formats.push(format!("\"{}\": \"{file}\"", format.name()));
    }
    let mut json = String::from("{\n");
    write!(
        json,
        "  \"vtu\": {{\n    \"file\": \"grid.vtu\",\n    \"formats\": {{{}}},\n    \"triangles\": {tris},\n    {}\n  }},\n",
        formats.join(", "),
        json_frame(&d)
    )?;

    // A series of three frames.
    let mut index = PvdIndex::new(dir.join("series.pvd"));
    let mut frames = Vec::new();
    for k in 0..3 {
        let time = 0.1 * k as f64;
        let file = format!("series/frame_{k:04}.vtu");
        let d = frame_data(&mesh, 1.0 + 0.5 * k as f64);
        index.write_frame(time, &file, &vtu_frame(&mesh, &d))?;
        frames.push(format!(
            "{{\n    \"time\": {time:e},\n    \"file\": \"{file}\",\n    {}\n  }}",
            json_frame(&d)
        ));
    }
    write!(
        json,
        "  \"pvd\": {{\"file\": \"series.pvd\", \"triangles\": {tris}, \"frames\": [\n  {}\n  ]}},\n",
        frames.join(",\n  ")
    )?;

    // OBJ with UV, at the displaced positions.
    write_obj(dir.join("grid.obj"), &mesh, &d.x)?;
    let uv = mesh.uv().ok_or("a grid has UV")?;
    write!(
        json,
        "  \"obj\": {{\n    \"file\": \"grid.obj\",\n    \"points\": {},\n    \"triangles\": {tris},\n    \"uv\": {}\n  }}\n}}\n",
        json_vec3(&d.x),
        json_vec2(uv)
    )?;
    drape_mesh::io::atomic_write(dir.join("reference.json"), |w| w.write_all(json.as_bytes()))?;
    println!(
        "wrote grid.vtu, grid-{{ascii,binary,binary-zlib}}.vtu, series.pvd (3 frames), grid.obj and reference.json to {} ({} vertices, {} triangles)",
        dir.display(),
        mesh.num_vertices(),
        mesh.num_triangles()
    );
    Ok(())
}
