//! ParaView output: one `.vtu` (XML unstructured grid) per frame with the fluid triangles, the
//! isolated fluid nodes as vertex cells, and the nodal fields; a `.pvd` collection lists the
//! frames with their times. Written with vtkio; the `.pvd` is a five-line XML file written here.

use crate::error::FluidError;
use crate::mesh::Mesh;
use crate::nodes::{NodeKind, Nodes};
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, UnstructuredGridPiece,
    Version, VertexNumbers, Vtk,
};

/// Writes one frame of the fluid to `path` (`.vtu`).
pub fn write_frame(path: &Path, nodes: &Nodes, mesh: &Mesh) -> Result<(), FluidError> {
    let n = nodes.len();
    let points: Vec<f64> = nodes.x.iter().flat_map(|x| [x.x, x.y, 0.0]).collect();
    let mut connectivity = Vec::with_capacity(3 * mesh.elements.len() + n);
    let mut offsets = Vec::with_capacity(mesh.elements.len() + n);
    let mut types = Vec::with_capacity(mesh.elements.len() + n);
    for e in &mesh.elements {
        connectivity.extend(e.iter().map(|&i| i as u64));
        offsets.push(connectivity.len() as u64);
        types.push(CellType::Triangle);
    }
    for i in 0..n {
        if nodes.is_fluid(i) && !mesh.in_mesh[i] {
            connectivity.push(i as u64);
            offsets.push(connectivity.len() as u64);
            types.push(CellType::Vertex);
        }
    }
    let vector = |name: &str, f: &dyn Fn(usize) -> [f64; 2]| {
        Attribute::DataArray(
            DataArray::vectors(name).with_data(
                (0..n)
                    .flat_map(|i| {
                        let v = f(i);
                        [v[0], v[1], 0.0]
                    })
                    .collect::<Vec<f64>>(),
            ),
        )
    };
    let scalar = |name: &str, f: &dyn Fn(usize) -> f64| {
        Attribute::DataArray(
            DataArray::scalars(name, 1).with_data((0..n).map(f).collect::<Vec<f64>>()),
        )
    };
    let point = vec![
        vector("velocity", &|i| [nodes.v[i].x, nodes.v[i].y]),
        scalar("pressure", &|i| nodes.p[i]),
        scalar("fluid_fraction", &|i| nodes.n_f[i]),
        scalar("wall", &|i| match nodes.kind[i] {
            NodeKind::Fluid => -1.0,
            NodeKind::Wall(w) => w as f64,
        }),
        scalar("free_surface", &|i| {
            if mesh.on_surface[i] {
                1.0
            } else {
                0.0
            }
        }),
    ];
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::from("fluid"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types,
            },
            data: Attributes {
                point,
                cell: vec![],
            },
        }),
    };
    vtk.export(path).map_err(|e| FluidError::Output {
        path: path.display().to_string(),
        detail: format!("{e:?}"),
    })
}

/// Writes a `.pvd` collection of `(time, file name relative to the .pvd)` frames.
pub fn write_collection(path: &Path, frames: &[(f64, String)]) -> Result<(), FluidError> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in frames {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    std::fs::write(path, s).map_err(|e| FluidError::Output {
        path: path.display().to_string(),
        detail: e.to_string(),
    })
}
