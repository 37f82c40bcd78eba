//! A reference solution file: an ASCII VTU unstructured grid of triangles (what drape writes with
//! `[output] format = "ascii"`, and what meshio writes with `binary=False`) with `Points` = the reference (undeformed) positions, as
//! scikit-fem's meshes are written, and a 3-component point field `displacement` (m). The field is
//! interpolated linearly on the file's triangles: a query point is projected onto the closest triangle
//! (found through a uniform bucket grid over the triangles' bounding boxes) and the displacement is
//! the barycentric combination of its corners' values, so identical meshes reproduce nodal values.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector3;

use crate::StudyError;

/// A reference displacement field on a triangle mesh.
pub struct ReferenceField {
    points: Vec<Vector3<f64>>,
    displacement: Vec<Vector3<f64>>,
    triangles: Vec<[usize; 3]>,
    cell: f64,
    lo: Vector3<f64>,
    buckets: HashMap<[i64; 3], Vec<usize>>,
    /// Points farther than this from every triangle are outside the mesh.
    pub tolerance: f64,
}

impl ReferenceField {
    /// Reads `path`.
    ///
    /// # Errors
    /// [`StudyError::Input`] naming the file and what is missing or unsupported.
    pub fn read(path: &Path) -> Result<ReferenceField, StudyError> {
        // Lossy: a binary VTU is not UTF-8, and its XML tags (all this reader looks at before the
        // values) are, so it is refused below by its `format` with a message that says what to do.
        let text = std::fs::read(path)
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .map_err(|e| {
                StudyError::Input(format!(
                    "--reference {}: cannot read it: {e}",
                    path.display()
                ))
            })?;
        let bad = |why: String| StudyError::Input(format!("--reference {}: {why}", path.display()));
        if !text.contains("UnstructuredGrid") {
            return Err(bad("not a VTU unstructured grid".into()));
        }
        let points = vectors(&array(&text, "Points", None).map_err(&bad)?).map_err(&bad)?;
        let displacement = vectors(&array(&text, "PointData", Some("displacement")).map_err(&bad)?)
            .map_err(&bad)?;
        if displacement.len() != points.len() {
            return Err(bad(format!(
                "{} points but {} displacement values",
                points.len(),
                displacement.len()
            )));
        }
        let numbers = |name: &str| -> Result<Vec<usize>, StudyError> {
            array(&text, "Cells", Some(name))
                .map_err(&bad)?
                .split_whitespace()
                .map(|t| {
                    t.parse::<usize>()
                        .map_err(|_| bad(format!("{name}: {t:?} is not an index")))
                })
                .collect()
        };
        let (conn, offsets, types) = (
            numbers("connectivity")?,
            numbers("offsets")?,
            numbers("types")?,
        );
        let mut triangles = Vec::new();
        let mut start = 0;
        for (k, &end) in offsets.iter().enumerate() {
            if end < start || end > conn.len() {
                return Err(bad(
                    "offsets are not increasing within the connectivity".into()
                ));
            }
            if types.get(k) == Some(&5) {
                let c = &conn[start..end];
                if c.len() != 3 || c.iter().any(|&i| i >= points.len()) {
                    return Err(bad(format!("triangle {k} has bad corners {c:?}")));
                }
                triangles.push([c[0], c[1], c[2]]);
            }
            start = end;
        }
        if triangles.is_empty() {
            return Err(bad("no triangles (VTK type 5) in its cells".into()));
        }
        Ok(ReferenceField::new(points, displacement, triangles))
    }

    fn new(
        points: Vec<Vector3<f64>>,
        displacement: Vec<Vector3<f64>>,
        triangles: Vec<[usize; 3]>,
    ) -> ReferenceField {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let diag = (hi - lo).norm().max(f64::MIN_POSITIVE);
        let tolerance = 1e-6 * diag;
        let mean: f64 = triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (points[t[0]], points[t[1]], points[t[2]]);
                (a.sup(&b).sup(&c) - a.inf(&b).inf(&c)).norm()
            })
            .sum::<f64>()
            / triangles.len() as f64;
        let cell = mean.max(1e-3 * diag);
        let mut field = ReferenceField {
            points,
            displacement,
            triangles,
            cell,
            lo,
            buckets: HashMap::new(),
            tolerance,
        };
        for (k, t) in field.triangles.iter().enumerate() {
            let (a, b, c) = (field.points[t[0]], field.points[t[1]], field.points[t[2]]);
            let tl = Vector3::repeat(tolerance);
            let (i0, i1) = (
                field.key(&(a.inf(&b).inf(&c) - tl)),
                field.key(&(a.sup(&b).sup(&c) + tl)),
            );
            for i in i0[0]..=i1[0] {
                for j in i0[1]..=i1[1] {
                    for l in i0[2]..=i1[2] {
                        field.buckets.entry([i, j, l]).or_default().push(k);
                    }
                }
            }
        }
        field
    }

    fn key(&self, p: &Vector3<f64>) -> [i64; 3] {
        let q = (p - self.lo) / self.cell;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    }

    /// The reference displacement at material point `x`, or `None` when `x` is farther than
    /// [`Self::tolerance`] from the mesh.
    pub fn at(&self, x: &Vector3<f64>) -> Option<Vector3<f64>> {
        let candidates = self.buckets.get(&self.key(x))?;
        let mut best: Option<(f64, Vector3<f64>)> = None;
        for &k in candidates {
            let t = self.triangles[k];
            let (d, w) = closest(
                x,
                &self.points[t[0]],
                &self.points[t[1]],
                &self.points[t[2]],
            );
            if best.is_none_or(|(bd, _)| d < bd) {
                let u = self.displacement[t[0]] * w[0]
                    + self.displacement[t[1]] * w[1]
                    + self.displacement[t[2]] * w[2];
                best = Some((d, u));
            }
        }
        best.filter(|(d, _)| *d <= self.tolerance).map(|(_, u)| u)
    }

    /// `max_i |u_i|` over the file's points (m).
    pub fn max_displacement(&self) -> f64 {
        self.displacement
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max)
    }
}

/// The text of the DataArray named `name` inside the `<section>` element (the first DataArray when
/// `name` is `None`), which must be ASCII.
fn array(text: &str, section: &str, name: Option<&str>) -> Result<String, String> {
    let open = format!("<{section}");
    let start = text
        .find(&open)
        .ok_or_else(|| format!("no <{section}> element"))?;
    let close = format!("</{section}>");
    let end = text[start..]
        .find(&close)
        .map(|e| start + e)
        .ok_or_else(|| format!("<{section}> is not closed"))?;
    let body = &text[start..end];
    let mut rest = body;
    while let Some(a) = rest.find("<DataArray") {
        let tag_end = rest[a..].find('>').ok_or("an unterminated DataArray tag")? + a;
        let tag = &rest[a..tag_end];
        let after = &rest[tag_end + 1..];
        let matches = name.is_none_or(|n| tag.contains(&format!("Name=\"{n}\"")));
        if matches {
            if !tag.contains("format=\"ascii\"") {
                return Err(format!(
                    "the {} array is not ASCII; write the reference mesh with meshio.write(..., \
                     binary=False) (docs/converge.md, \"Reference solution files\")",
                    name.unwrap_or(section)
                ));
            }
            let data_end = after.find("</DataArray>").ok_or("an unclosed DataArray")?;
            return Ok(after[..data_end].to_string());
        }
        rest = after;
    }
    Err(match name {
        Some(n) => format!("no `{n}` array in <{section}>"),
        None => format!("no DataArray in <{section}>"),
    })
}

fn vectors(data: &str) -> Result<Vec<Vector3<f64>>, String> {
    let v: Vec<f64> = data
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{t:?} is not a finite number"))
        })
        .collect::<Result<_, _>>()?;
    if v.len() % 3 != 0 {
        return Err(format!("{} numbers, not a multiple of 3", v.len()));
    }
    Ok(v.chunks(3)
        .map(|c| Vector3::new(c[0], c[1], c[2]))
        .collect())
}

/// The distance from `p` to triangle `abc` and the barycentric weights of the closest point
/// (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> (f64, [f64; 3]) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    let w = if d1 <= 0.0 && d2 <= 0.0 {
        [1.0, 0.0, 0.0]
    } else {
        let bp = p - b;
        let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
        let cp = p - c;
        let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
        let vc = d1 * d4 - d3 * d2;
        let vb = d5 * d2 - d1 * d6;
        let va = d3 * d6 - d5 * d4;
        if d3 >= 0.0 && d4 <= d3 {
            [0.0, 1.0, 0.0]
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            [1.0 - v, v, 0.0]
        } else if d6 >= 0.0 && d5 <= d6 {
            [0.0, 0.0, 1.0]
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            [1.0 - w, 0.0, w]
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            [0.0, 1.0 - w, w]
        } else {
            let denom = 1.0 / (va + vb + vc);
            let (v, w) = (vb * denom, vc * denom);
            [1.0 - v - w, v, w]
        }
    };
    let q = a * w[0] + b * w[1] + c * w[2];
    ((p - q).norm(), w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in two triangles with the affine field u = (x + 2y, -y, 3): linear interpolation
    /// reproduces it everywhere inside, and nothing is returned off the mesh.
    #[test]
    fn affine_fields_are_reproduced_and_outside_points_rejected() {
        let points = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let u = |p: &Vector3<f64>| Vector3::new(p.x + 2.0 * p.y, -p.y, 3.0);
        let displacement = points.iter().map(u).collect();
        let f = ReferenceField::new(points, displacement, vec![[0, 1, 2], [0, 2, 3]]);
        for q in [[0.3, 0.2], [0.9, 0.95], [0.0, 1.0], [0.5, 0.5], [0.01, 0.7]] {
            let p = Vector3::new(q[0], q[1], 0.0);
            let got = f.at(&p).expect("inside");
            assert!((got - u(&p)).norm() < 1e-12, "{q:?}: {got:?}");
        }
        assert!(f.at(&Vector3::new(1.5, 0.5, 0.0)).is_none());
        assert!(f.at(&Vector3::new(0.5, 0.5, 0.1)).is_none());
        assert!((f.max_displacement() - (9.0f64 + 1.0 + 9.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn binary_arrays_are_refused_with_the_fix() {
        let text = r#"<UnstructuredGrid><Points><DataArray type="Float64" format="binary">AAAA</DataArray></Points></UnstructuredGrid>"#;
        let e = array(text, "Points", None).unwrap_err();
        assert!(e.contains("binary=False"), "{e}");
    }
}
