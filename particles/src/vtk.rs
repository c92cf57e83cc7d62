//! ParaView output: one `.vtp` (XML poly data) per frame, a vertex per particle with its id,
//! radius, velocity, angular velocity, force and contact count. Use ParaView's "Glyph" filter
//! with scale by `radius` (scale factor 2) to see the particles as discs or spheres.

use crate::dem::Dem;
use crate::space::Space;
use crate::DemError;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, PolyDataPiece, Version, VertexNumbers,
    Vtk,
};

/// Writes the particles of `dem` to `path` (`.vtp`).
pub fn write_frame<S: Space>(path: &Path, dem: &Dem<S>) -> Result<(), DemError> {
    let p = dem.particles();
    let n = p.len();
    let points: Vec<f64> = p.x.iter().flat_map(|&x| S::to_xyz(x)).collect();
    let vector =
        |name: &str, data: Vec<f64>| Attribute::DataArray(DataArray::vectors(name).with_data(data));
    let scalar = |name: &str, data: Vec<f64>| {
        Attribute::DataArray(DataArray::scalars(name, 1).with_data(data))
    };
    let point = vec![
        scalar("id", p.id.iter().map(|&i| i as f64).collect()),
        scalar("radius", p.radius.clone()),
        vector("velocity", p.v.iter().flat_map(|&v| S::to_xyz(v)).collect()),
        vector(
            "angular_velocity",
            p.w.iter().flat_map(|&w| S::angular_to_xyz(w)).collect(),
        ),
        vector(
            "force",
            p.force.iter().flat_map(|&f| S::to_xyz(f)).collect(),
        ),
        scalar(
            "contacts",
            dem.state.contacts.iter().map(|&c| c as f64).collect(),
        ),
    ];
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::from("particles"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: points.into(),
            verts: Some(VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            }),
            lines: None,
            polys: None,
            strips: None,
            data: Attributes {
                point,
                cell: vec![],
            },
        }),
    };
    vtk.export(path).map_err(|e| DemError::Output {
        path: path.display().to_string(),
        detail: format!("{e:?}"),
    })
}
