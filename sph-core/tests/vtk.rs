//! The 3D VTK output opens in a VTK reader: a snapshot of a fluid and a wall set
//! (`io::write_vtp`) and a time series of them (`io::write_pvd`) read back with vtkio (an
//! XML PolyData parser independent of our writer) and, for the ParaView collection, an XML
//! parser: point count, 3D coordinates, the point-data arrays' names, component counts and
//! values, and each series entry's time and file.

use sph_core::io::{write_pvd, write_vtp};
use sph_core::{ParticleKind, ParticleSet, Vector};
use std::path::{Path, PathBuf};
use vtkio::model::{Attribute, DataSet, ElementType, IOBuffer, Piece, VertexNumbers};

/// A 3D fluid set, 4 x 3 x 2 particles off a lattice, with every field distinct per
/// particle and the named fields `psi` (scalar) and `shift` (vector), at phase `t`.
fn fluid(t: f64) -> ParticleSet<3> {
    let mut s = ParticleSet::<3>::new();
    s.add_scalar("psi", 0.0);
    s.add_vector("shift");
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..4 {
                let last = s.len();
                let n = last as f64;
                let x = Vector::<3>::new(
                    0.1 * i as f64 + 1.0 / 3.0,
                    -0.2 * j as f64 + 1e-7 * n,
                    0.3 * k as f64 - 2.5e-3,
                );
                let v = Vector::<3>::new((n + t).sin(), -(n + t).cos(), 1e-12 * n - t);
                s.push(
                    x,
                    v,
                    1000.0 + n / 7.0,
                    101325.0 * (n + t) / 3.0,
                    1e-3 * (1.0 + n),
                );
                s.scalars[0].1[last] = (n * t).exp();
                s.vectors[0].1[last] = Vector::<3>::new(n, -1e-9 * n, t);
            }
        }
    }
    // The volume differs from m / rho: the reader must see the stored field.
    for (i, vol) in s.vol.iter_mut().enumerate() {
        *vol = 1e-6 * (i as f64 + 0.5);
    }
    s
}

/// A 3D wall set of 5 particles with `psi` but without `shift` (so `shift`, not common to
/// both sets, is not written).
fn walls() -> ParticleSet<3> {
    let mut s = ParticleSet::<3>::new();
    s.add_scalar("psi", 0.0);
    for i in 0..5 {
        let f = i as f64;
        s.push(
            Vector::<3>::new(-0.05 * f, 0.0, 1.0 + f),
            Vector::zeros(),
            1000.0,
            -5.0 * f,
            0.002,
        );
        s.scalars[0].1[i] = -f;
    }
    s
}

/// The values of an IO buffer as `f64` (ids and kinds are written as Int64).
fn as_f64(b: &IOBuffer) -> Vec<f64> {
    match b {
        IOBuffer::F64(v) => v.clone(),
        IOBuffer::F32(v) => v.iter().map(|&x| x as f64).collect(),
        IOBuffer::I64(v) => v.iter().map(|&x| x as f64).collect(),
        IOBuffer::I32(v) => v.iter().map(|&x| x as f64).collect(),
        IOBuffer::U64(v) => v.iter().map(|&x| x as f64).collect(),
        other => panic!("unexpected buffer type {other:?}"),
    }
}

/// What we expect of one point-data array: its name, component count and values (the sets
/// in the order written, fluid first).
fn expected(
    fluid: &ParticleSet<3>,
    walls: &ParticleSet<3>,
) -> Vec<(&'static str, usize, Vec<f64>)> {
    let sets = [fluid, walls];
    let scalars = |get: &dyn Fn(&ParticleSet<3>, usize) -> f64| -> Vec<f64> {
        sets.iter()
            .flat_map(|s| (0..s.len()).map(move |i| get(s, i)))
            .collect()
    };
    let vectors = |get: &dyn Fn(&ParticleSet<3>, usize) -> Vector<3>| -> Vec<f64> {
        sets.iter()
            .flat_map(|s| {
                (0..s.len()).flat_map(move |i| get(s, i).iter().copied().collect::<Vec<_>>())
            })
            .collect()
    };
    vec![
        ("velocity", 3, vectors(&|s, i| s.v[i])),
        ("density", 1, scalars(&|s, i| s.rho[i])),
        ("pressure", 1, scalars(&|s, i| s.p[i])),
        ("mass", 1, scalars(&|s, i| s.m[i])),
        ("volume", 1, scalars(&|s, i| s.vol[i])),
        ("id", 1, scalars(&|s, i| s.id[i] as f64)),
        (
            "kind",
            1,
            sets.iter()
                .zip([ParticleKind::Fluid, ParticleKind::Wall])
                .flat_map(|(s, k)| std::iter::repeat_n(k as u8 as f64, s.len()))
                .collect(),
        ),
        ("psi", 1, scalars(&|s, i| s.scalar("psi").unwrap()[i])),
    ]
}

/// Reads `path` with vtkio and checks it against the sets it was written from.
fn check_vtp(path: &Path, fluid: &ParticleSet<3>, walls: &ParticleSet<3>) {
    let vtk = vtkio::Vtk::import(path)
        .unwrap_or_else(|e| panic!("vtkio reads {}: {e:?}", path.display()));
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("{}: not PolyData: {:?}", path.display(), vtk.data);
    };
    assert_eq!(pieces.len(), 1, "one piece");
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("an inline piece");
    };
    let n = fluid.len() + walls.len();
    assert_eq!(piece.num_points(), n);
    // Points: three components each, the coordinates to the last bit (the ASCII values are
    // the shortest representation that reads back exactly).
    let pts = as_f64(&piece.points);
    let want: Vec<f64> = fluid
        .x
        .iter()
        .chain(&walls.x)
        .flat_map(|x| [x[0], x[1], x[2]])
        .collect();
    assert_eq!(pts, want, "points");
    assert!(
        pts.chunks(3).any(|p| p[2] != 0.0),
        "the points are 3D (z is written)"
    );
    // One vertex cell per particle.
    match &piece.verts {
        Some(VertexNumbers::XML {
            connectivity,
            offsets,
        }) => {
            assert_eq!(connectivity, &(0..n as u64).collect::<Vec<_>>());
            assert_eq!(offsets, &(1..=n as u64).collect::<Vec<_>>());
        }
        other => panic!("verts: {other:?}"),
    }
    for kind in [&piece.lines, &piece.polys, &piece.strips] {
        assert!(
            kind.as_ref().is_none_or(|v| v.num_cells() == 0),
            "no other cells: {kind:?}"
        );
    }
    // Point data: the names, component counts and values, and nothing else.
    let arrays: Vec<(String, u32, Vec<f64>)> = piece
        .data
        .point
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => {
                let comps = match &d.elem {
                    ElementType::Scalars { num_comp, .. } => *num_comp,
                    ElementType::Vectors => 3,
                    ElementType::Generic(c) => *c,
                    other => panic!("{}: element type {other:?}", d.name),
                };
                (d.name.clone(), comps, as_f64(&d.data))
            }
            other => panic!("a field attribute: {other:?}"),
        })
        .collect();
    let want = expected(fluid, walls);
    let names: Vec<&str> = arrays.iter().map(|a| a.0.as_str()).collect();
    let want_names: Vec<&str> = want.iter().map(|a| a.0).collect();
    assert_eq!(names, want_names, "point-data arrays");
    for ((name, comps, values), (_, want_comps, want_values)) in arrays.iter().zip(&want) {
        assert_eq!(*comps as usize, *want_comps, "{name}: components");
        assert_eq!(values.len(), n * want_comps, "{name}: values");
        assert_eq!(values, want_values, "{name}");
    }
    assert!(piece.data.cell.is_empty(), "no cell data");
}

/// A fresh folder for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sphcore-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_3d_snapshot_reads_back_in_vtkio_with_every_field() {
    let dir = scratch("vtk3d");
    let path = dir.join("snap.vtp");
    let (f, w) = (fluid(0.25), walls());
    write_vtp(
        &path,
        &[(ParticleKind::Fluid, &f), (ParticleKind::Wall, &w)],
    )
    .unwrap();
    check_vtp(&path, &f, &w);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_3d_time_series_reads_back_entry_by_entry() {
    // As the runner writes it: snapshots/NNNNNN.vtp and snapshots.pvd beside the folder.
    let dir = scratch("pvd3d");
    std::fs::create_dir_all(dir.join("snapshots")).unwrap();
    let times = [0.0, 0.125, 1.0 / 3.0, 2.5];
    let w = walls();
    let mut entries = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        let file = format!("snapshots/{k:06}.vtp");
        write_vtp(
            &dir.join(&file),
            &[(ParticleKind::Fluid, &fluid(t)), (ParticleKind::Wall, &w)],
        )
        .unwrap();
        entries.push((t, file));
    }
    let pvd = dir.join("snapshots.pvd");
    write_pvd(&pvd, entries.iter().map(|(t, f)| (*t, f.as_str()))).unwrap();

    let text = std::fs::read_to_string(&pvd).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the .pvd is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "VTKFile");
    assert_eq!(root.attribute("type"), Some("Collection"));
    let collections: Vec<_> = root.children().filter(|c| c.is_element()).collect();
    assert_eq!(collections.len(), 1);
    assert_eq!(collections[0].tag_name().name(), "Collection");
    let sets: Vec<_> = collections[0]
        .children()
        .filter(|c| c.is_element())
        .collect();
    assert_eq!(sets.len(), times.len());
    for (k, (node, &t)) in sets.iter().zip(&times).enumerate() {
        assert_eq!(node.tag_name().name(), "DataSet");
        let step: f64 = node
            .attribute("timestep")
            .expect("a timestep")
            .parse()
            .expect("a number");
        assert_eq!(step, t, "entry {k}: the time to the last bit");
        let file = node.attribute("file").expect("a file");
        let path = pvd.parent().unwrap().join(file);
        assert!(path.is_file(), "entry {k}: {} exists", path.display());
        check_vtp(&path, &fluid(t), &w);
    }
    let _ = std::fs::remove_dir_all(dir);
}
