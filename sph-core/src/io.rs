//! Output: CSV snapshots and curves, VTK XML PolyData (.vtp) snapshots that ParaView opens,
//! and binary checkpoints that restore a run bit for bit.

use crate::particles::{ParticleKind, ParticleSet, Vector};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;
use thiserror::Error;

/// Output errors.
#[derive(Debug, Error)]
pub enum IoError {
    /// File system error, with the path.
    #[error("{path}: {source}")]
    File {
        /// The path.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// CSV error.
    #[error("CSV: {0}")]
    Csv(#[from] csv::Error),
    /// A checkpoint file that is not one, or of another dimension.
    #[error("checkpoint {path}: {what}")]
    BadCheckpoint {
        /// The path.
        path: String,
        /// What is wrong.
        what: String,
    },
}

fn file_err(path: &Path) -> impl Fn(std::io::Error) -> IoError + '_ {
    move |source| IoError::File {
        path: path.display().to_string(),
        source,
    }
}

fn create(path: &Path) -> Result<BufWriter<File>, IoError> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(file_err(path))?;
        }
    }
    Ok(BufWriter::new(File::create(path).map_err(file_err(path))?))
}

/// Writes a CSV file of named columns (one row per entry of the row iterator).
pub fn write_columns<I, R>(path: &Path, header: &[&str], rows: I) -> Result<(), IoError>
where
    I: IntoIterator<Item = R>,
    R: AsRef<[f64]>,
{
    let mut w = csv::Writer::from_writer(create(path)?);
    w.write_record(header)?;
    for row in rows {
        let row = row.as_ref();
        debug_assert_eq!(row.len(), header.len());
        w.write_record(row.iter().map(|v| format!("{v:e}")))?;
    }
    w.flush().map_err(file_err(path))?;
    Ok(())
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Writes every particle of the given sets, one row each, with all fields.
pub fn write_snapshot_csv<const D: usize>(
    path: &Path,
    sets: &[(ParticleKind, &ParticleSet<D>)],
) -> Result<(), IoError> {
    let mut w = csv::Writer::from_writer(create(path)?);
    let mut header: Vec<String> = Vec::new();
    header.push("kind".into());
    header.push("id".into());
    header.extend((0..D).map(|a| AXES[a].to_string()));
    header.extend((0..D).map(|a| format!("v{}", AXES[a])));
    header.extend(["rho", "p", "m", "vol"].map(String::from));
    // Named fields of the first set (sets of other layouts get empty cells).
    let named: Vec<String> = sets
        .first()
        .map(|(_, s)| s.scalars.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default();
    header.extend(named.iter().cloned());
    w.write_record(&header)?;
    for (kind, set) in sets {
        for i in 0..set.len() {
            let mut rec: Vec<String> = vec![(*kind as u8).to_string(), set.id[i].to_string()];
            rec.extend((0..D).map(|a| format!("{:e}", set.x[i][a])));
            rec.extend((0..D).map(|a| format!("{:e}", set.v[i][a])));
            for v in [set.rho[i], set.p[i], set.m[i], set.vol[i]] {
                rec.push(format!("{v:e}"));
            }
            for n in &named {
                rec.push(
                    set.scalar(n)
                        .map(|f| format!("{:e}", f[i]))
                        .unwrap_or_default(),
                );
            }
            w.write_record(&rec)?;
        }
    }
    w.flush().map_err(file_err(path))?;
    Ok(())
}

/// Writes a ParaView collection (`.pvd`) of snapshot files with their times, so that ParaView
/// opens them as one time series. `files` are paths relative to the `.pvd`'s folder.
pub fn write_pvd<'a>(
    path: &Path,
    entries: impl IntoIterator<Item = (f64, &'a str)>,
) -> Result<(), IoError> {
    let mut w = create(path)?;
    let e = file_err(path);
    (|| -> std::io::Result<()> {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (t, file) in entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>"
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")?;
        w.flush()
    })()
    .map_err(e)
}

/// Writes a VTK XML PolyData file (ASCII) with every particle as a vertex and every field
/// as point data: velocity, density, pressure, mass, volume, id, kind and the named fields
/// common to all sets.
pub fn write_vtp<const D: usize>(
    path: &Path,
    sets: &[(ParticleKind, &ParticleSet<D>)],
) -> Result<(), IoError> {
    let mut w = create(path)?;
    let n: usize = sets.iter().map(|(_, s)| s.len()).sum();
    let e = file_err(path);
    let pad = |v: &Vector<D>| -> [f64; 3] {
        let mut o = [0.0; 3];
        for a in 0..D.min(3) {
            o[a] = v[a];
        }
        o
    };
    let mut out = String::with_capacity(64 * n + 1024);
    use std::fmt::Write as _;
    let _ = writeln!(out, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        out,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(out, "<PolyData>");
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    let _ = writeln!(out, "<PointData Scalars=\"pressure\" Vectors=\"velocity\">");
    let vec_array =
        |out: &mut String, name: &str, get: &dyn Fn(&ParticleSet<D>, usize) -> Vector<D>| {
            let _ = writeln!(
            out,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
            for (_, s) in sets {
                for i in 0..s.len() {
                    let p = pad(&get(s, i));
                    let _ = writeln!(out, "{:e} {:e} {:e}", p[0], p[1], p[2]);
                }
            }
            let _ = writeln!(out, "</DataArray>");
        };
    let scalar_array =
        |out: &mut String,
         name: &str,
         ty: &str,
         get: &dyn Fn(ParticleKind, &ParticleSet<D>, usize) -> f64| {
            let _ = writeln!(
                out,
                "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
            );
            for (k, s) in sets {
                for i in 0..s.len() {
                    let _ = writeln!(out, "{:e}", get(*k, s, i));
                }
            }
            let _ = writeln!(out, "</DataArray>");
        };
    vec_array(&mut out, "velocity", &|s, i| s.v[i]);
    scalar_array(&mut out, "density", "Float64", &|_, s, i| s.rho[i]);
    scalar_array(&mut out, "pressure", "Float64", &|_, s, i| s.p[i]);
    scalar_array(&mut out, "mass", "Float64", &|_, s, i| s.m[i]);
    scalar_array(&mut out, "volume", "Float64", &|_, s, i| s.vol[i]);
    let _ = writeln!(
        out,
        "<DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">"
    );
    for (_, s) in sets {
        for i in 0..s.len() {
            let _ = writeln!(out, "{}", s.id[i]);
        }
    }
    let _ = writeln!(out, "</DataArray>");
    let _ = writeln!(
        out,
        "<DataArray type=\"Int64\" Name=\"kind\" format=\"ascii\">"
    );
    for (k, s) in sets {
        for _ in 0..s.len() {
            let _ = writeln!(out, "{}", *k as u8);
        }
    }
    let _ = writeln!(out, "</DataArray>");
    // Named fields present in every set.
    if let Some((_, first)) = sets.first() {
        for (name, _) in &first.scalars {
            if sets.iter().all(|(_, s)| s.scalar(name).is_some()) {
                scalar_array(&mut out, name, "Float64", &|_, s, i| {
                    s.scalar(name).unwrap()[i]
                });
            }
        }
        for (name, _) in &first.vectors {
            if sets.iter().all(|(_, s)| s.vector(name).is_some()) {
                vec_array(&mut out, name, &|s, i| s.vector(name).unwrap()[i]);
            }
        }
    }
    let _ = writeln!(out, "</PointData>");
    let _ = writeln!(out, "<Points>");
    vec_array(&mut out, "points", &|s, i| s.x[i]);
    let _ = writeln!(out, "</Points>");
    let _ = writeln!(out, "<Verts>");
    let _ = writeln!(
        out,
        "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    );
    for i in 0..n {
        let _ = writeln!(out, "{i}");
    }
    let _ = writeln!(out, "</DataArray>");
    let _ = writeln!(
        out,
        "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    );
    for i in 0..n {
        let _ = writeln!(out, "{}", i + 1);
    }
    let _ = writeln!(out, "</DataArray>");
    let _ = writeln!(out, "</Verts>");
    let _ = writeln!(out, "</Piece>");
    let _ = writeln!(out, "</PolyData>");
    let _ = writeln!(out, "</VTKFile>");
    w.write_all(out.as_bytes()).map_err(&e)?;
    w.flush().map_err(&e)?;
    Ok(())
}

/// A solver's full state: time, step, the particle sets and named solver scalars, enough for
/// a bit-for-bit continuation.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint<const D: usize> {
    /// Time.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Fluid set.
    pub fluid: ParticleSet<D>,
    /// Wall set.
    pub walls: ParticleSet<D>,
    /// Named solver scalars (e.g. the last time step).
    pub values: Vec<(String, f64)>,
    /// Named solver arrays (e.g. rates carried between steps).
    pub arrays: Vec<(String, Vec<f64>)>,
}

const MAGIC: &[u8; 8] = b"SPHCKPT1";

struct Enc<W: Write>(W);
impl<W: Write> Enc<W> {
    fn u64(&mut self, v: u64) -> std::io::Result<()> {
        self.0.write_all(&v.to_le_bytes())
    }
    fn f64(&mut self, v: f64) -> std::io::Result<()> {
        self.0.write_all(&v.to_bits().to_le_bytes())
    }
    fn f64s(&mut self, v: &[f64]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        for x in v {
            self.f64(*x)?;
        }
        Ok(())
    }
    fn str(&mut self, s: &str) -> std::io::Result<()> {
        self.u64(s.len() as u64)?;
        self.0.write_all(s.as_bytes())
    }
    fn vecs<const D: usize>(&mut self, v: &[Vector<D>]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        for x in v {
            for a in 0..D {
                self.f64(x[a])?;
            }
        }
        Ok(())
    }
    fn set<const D: usize>(&mut self, s: &ParticleSet<D>) -> std::io::Result<()> {
        self.vecs(&s.x)?;
        self.vecs(&s.v)?;
        self.f64s(&s.rho)?;
        self.f64s(&s.p)?;
        self.f64s(&s.m)?;
        self.f64s(&s.vol)?;
        self.u64(s.id.len() as u64)?;
        for &i in &s.id {
            self.u64(i as u64)?;
        }
        self.u64(s.scalars.len() as u64)?;
        for (n, f) in &s.scalars {
            self.str(n)?;
            self.f64s(f)?;
        }
        self.u64(s.vectors.len() as u64)?;
        for (n, f) in &s.vectors {
            self.str(n)?;
            self.vecs(f)?;
        }
        Ok(())
    }
}

struct Dec<R: Read>(R);
impl<R: Read> Dec<R> {
    fn u64(&mut self) -> std::io::Result<u64> {
        let mut b = [0u8; 8];
        self.0.read_exact(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }
    fn len(&mut self) -> std::io::Result<usize> {
        let n = self.u64()?;
        if n > 1 << 34 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "length too large",
            ));
        }
        Ok(n as usize)
    }
    fn f64(&mut self) -> std::io::Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f64s(&mut self) -> std::io::Result<Vec<f64>> {
        let n = self.len()?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn str(&mut self) -> std::io::Result<String> {
        let n = self.len()?;
        let mut b = vec![0u8; n];
        self.0.read_exact(&mut b)?;
        String::from_utf8(b).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
    }
    fn vecs<const D: usize>(&mut self) -> std::io::Result<Vec<Vector<D>>> {
        let n = self.len()?;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let mut v = Vector::<D>::zeros();
            for a in 0..D {
                v[a] = self.f64()?;
            }
            out.push(v);
        }
        Ok(out)
    }
    fn set<const D: usize>(&mut self) -> std::io::Result<ParticleSet<D>> {
        let x = self.vecs()?;
        let v = self.vecs()?;
        let rho = self.f64s()?;
        let p = self.f64s()?;
        let m = self.f64s()?;
        let vol = self.f64s()?;
        let n = self.len()?;
        let id = (0..n)
            .map(|_| self.u64().map(|i| i as u32))
            .collect::<Result<_, _>>()?;
        let ns = self.len()?;
        let mut scalars = Vec::with_capacity(ns);
        for _ in 0..ns {
            scalars.push((self.str()?, self.f64s()?));
        }
        let nv = self.len()?;
        let mut vectors = Vec::with_capacity(nv);
        for _ in 0..nv {
            vectors.push((self.str()?, self.vecs()?));
        }
        Ok(ParticleSet {
            x,
            v,
            rho,
            p,
            m,
            vol,
            id,
            scalars,
            vectors,
        })
    }
}

impl<const D: usize> Checkpoint<D> {
    /// Writes the checkpoint (every float as its exact bits).
    pub fn write(&self, path: &Path) -> Result<(), IoError> {
        let e = file_err(path);
        let mut enc = Enc(create(path)?);
        (|| -> std::io::Result<()> {
            enc.0.write_all(MAGIC)?;
            enc.u64(D as u64)?;
            enc.f64(self.time)?;
            enc.u64(self.step)?;
            enc.set(&self.fluid)?;
            enc.set(&self.walls)?;
            enc.u64(self.values.len() as u64)?;
            for (n, v) in &self.values {
                enc.str(n)?;
                enc.f64(*v)?;
            }
            enc.u64(self.arrays.len() as u64)?;
            for (n, v) in &self.arrays {
                enc.str(n)?;
                enc.f64s(v)?;
            }
            enc.0.flush()
        })()
        .map_err(e)
    }

    /// Reads a checkpoint written by [`write`](Self::write) for the same dimension.
    pub fn read(path: &Path) -> Result<Self, IoError> {
        let bad = |what: String| IoError::BadCheckpoint {
            path: path.display().to_string(),
            what,
        };
        let f = File::open(path).map_err(file_err(path))?;
        let mut dec = Dec(BufReader::new(f));
        let mut magic = [0u8; 8];
        dec.0
            .read_exact(&mut magic)
            .map_err(|e| bad(e.to_string()))?;
        if &magic != MAGIC {
            return Err(bad("not a sphbench checkpoint".into()));
        }
        let d = dec.u64().map_err(|e| bad(e.to_string()))?;
        if d as usize != D {
            return Err(bad(format!("written in {d}D, read as {D}D")));
        }
        (|| -> std::io::Result<Self> {
            let time = dec.f64()?;
            let step = dec.u64()?;
            let fluid = dec.set()?;
            let walls = dec.set()?;
            let nv = dec.len()?;
            let mut values = Vec::with_capacity(nv);
            for _ in 0..nv {
                values.push((dec.str()?, dec.f64()?));
            }
            let na = dec.len()?;
            let mut arrays = Vec::with_capacity(na);
            for _ in 0..na {
                arrays.push((dec.str()?, dec.f64s()?));
            }
            Ok(Checkpoint {
                time,
                step,
                fluid,
                walls,
                values,
                arrays,
            })
        })()
        .map_err(|e| bad(e.to_string()))
    }

    /// A named solver scalar.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// A named solver array.
    pub fn array(&self, name: &str) -> Option<&[f64]> {
        self.arrays
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pvd_lists_its_snapshots_with_their_times() {
        let dir = std::env::temp_dir().join(format!("pvd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.pvd");
        write_pvd(&path, [(0.0, "s/000000.vtp"), (0.25, "s/000001.vtp")]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(text.starts_with("<?xml") && text.contains("type=\"Collection\""));
        assert!(text.contains("timestep=\"2.5e-1\" group=\"\" part=\"0\" file=\"s/000001.vtp\""));
        assert_eq!(text.matches("<DataSet").count(), 2);
    }

    fn sample() -> ParticleSet<2> {
        let mut s = ParticleSet::<2>::new();
        s.add_scalar("psi", 0.0);
        s.add_vector("shift");
        for i in 0..10 {
            let f = i as f64 * 0.1 + 1.0 / 3.0;
            s.push(
                Vector::<2>::new(f, f.sin()),
                Vector::<2>::new(-f, f.exp()),
                1000.0 + f,
                f * 1e3,
                0.01,
            );
            s.scalars[0].1[i] = f.cos();
            s.vectors[0].1[i] = Vector::<2>::new(f.tan(), 1e-300 * f);
        }
        s
    }

    #[test]
    fn checkpoint_round_trip_is_exact() {
        let dir = std::env::temp_dir().join(format!("sphcore-ckpt-{}", std::process::id()));
        let path = dir.join("state.ckpt");
        let cp = Checkpoint {
            time: 0.1 + 0.2,
            step: 12345,
            fluid: sample(),
            walls: {
                let mut w = sample();
                w.x.truncate(3);
                w.v.truncate(3);
                w.rho.truncate(3);
                w.p.truncate(3);
                w.m.truncate(3);
                w.vol.truncate(3);
                w.id.truncate(3);
                w.scalars.clear();
                w.vectors.clear();
                w
            },
            values: vec![("dt".into(), 1.0 / 7.0)],
            arrays: vec![("drho".into(), vec![f64::MIN_POSITIVE, -0.0, 1e308])],
        };
        cp.write(&path).unwrap();
        let back = Checkpoint::<2>::read(&path).unwrap();
        assert_eq!(back, cp);
        assert_eq!(back.value("dt"), Some(1.0 / 7.0));
        assert!(matches!(
            Checkpoint::<3>::read(&path),
            Err(IoError::BadCheckpoint { .. })
        ));
        std::fs::write(&path, b"garbage").unwrap();
        assert!(Checkpoint::<2>::read(&path).is_err());
        let _ = std::fs::remove_dir_all(dir);
    }

    /// Extracts the DataArray elements of a VTP text: (name, components, values).
    fn parse_arrays(text: &str) -> Vec<(String, usize, Vec<f64>)> {
        let mut out = Vec::new();
        let mut rest = text;
        while let Some(start) = rest.find("<DataArray") {
            let tag_end = rest[start..].find('>').unwrap() + start;
            let tag = &rest[start..tag_end];
            let attr = |a: &str| {
                tag.find(&format!("{a}=\"")).map(|k| {
                    let s = &tag[k + a.len() + 2..];
                    s[..s.find('"').unwrap()].to_string()
                })
            };
            let close = rest[tag_end..].find("</DataArray>").unwrap() + tag_end;
            let body = &rest[tag_end + 1..close];
            let vals: Vec<f64> = body
                .split_whitespace()
                .map(|t| t.parse().unwrap())
                .collect();
            out.push((
                attr("Name").unwrap_or_default(),
                attr("NumberOfComponents")
                    .map(|c| c.parse().unwrap())
                    .unwrap_or(1),
                vals,
            ));
            rest = &rest[close + 12..];
        }
        out
    }

    #[test]
    fn vtp_is_well_formed() {
        let dir = std::env::temp_dir().join(format!("sphcore-vtp-{}", std::process::id()));
        let path = dir.join("snap.vtp");
        let f = sample();
        let mut w = ParticleSet::<2>::new();
        w.add_scalar("psi", 0.0);
        w.push(
            Vector::<2>::new(-0.1, 0.0),
            Vector::zeros(),
            1000.0,
            5.0,
            0.01,
        );
        write_vtp(
            &path,
            &[(ParticleKind::Fluid, &f), (ParticleKind::Wall, &w)],
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<?xml"));
        // Tags balance.
        for tag in [
            "VTKFile",
            "PolyData",
            "Piece",
            "PointData",
            "Points",
            "Verts",
            "DataArray",
        ] {
            let open = text.matches(&format!("<{tag} ")).count()
                + text.matches(&format!("<{tag}>")).count();
            let close = text.matches(&format!("</{tag}>")).count();
            assert_eq!(open, close, "{tag}");
        }
        let n = 11;
        assert!(text.contains(&format!("NumberOfPoints=\"{n}\"")));
        let arrays = parse_arrays(&text);
        for (name, comp, vals) in &arrays {
            assert_eq!(vals.len(), n * comp, "array {name}");
        }
        let names: Vec<_> = arrays.iter().map(|a| a.0.as_str()).collect();
        for want in [
            "velocity",
            "density",
            "pressure",
            "mass",
            "volume",
            "id",
            "kind",
            "psi",
            "points",
            "connectivity",
            "offsets",
        ] {
            assert!(names.contains(&want), "missing {want}");
        }
        let p = &arrays.iter().find(|a| a.0 == "pressure").unwrap().2;
        assert_eq!(p[10], 5.0);
        let pts = &arrays.iter().find(|a| a.0 == "points").unwrap().2;
        assert_eq!(pts[30], -0.1);

        let csv_path = dir.join("snap.csv");
        write_snapshot_csv(
            &csv_path,
            &[(ParticleKind::Fluid, &f), (ParticleKind::Wall, &w)],
        )
        .unwrap();
        let mut r = csv::Reader::from_path(&csv_path).unwrap();
        assert_eq!(r.headers().unwrap().len(), 2 + 2 + 2 + 4 + 1);
        assert_eq!(r.records().count(), n);
        let _ = std::fs::remove_dir_all(dir);
    }
}
