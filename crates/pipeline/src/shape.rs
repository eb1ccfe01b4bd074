//! The 3-D car model of the top-down terms: the wireframe seen by a camera
//! (shape) and its points' projected alpha shape (volume).

use geometry::Camera;
use hog3d::{ShapeModel, Wireframe};
use volume_bounds::{AlphaParams, VolumeModel};

use crate::error::Result;

/// The wireframe's shape and volume models for one camera.
#[derive(Debug)]
pub struct CarModel3d {
    /// Projected edge primitives against HOG.
    pub shape: ShapeModel,
    /// The projected volume of the primitives' points.
    pub volume: VolumeModel,
    cell_size: usize,
}

impl CarModel3d {
    /// The models of a wireframe for a camera (HOG cells of `cell_size`).
    ///
    /// # Errors
    /// [`crate::Error::Volume`] if the wireframe has no points.
    pub fn new(
        wireframe: &Wireframe,
        camera: Camera,
        cell_size: usize,
        alpha: AlphaParams,
    ) -> Result<CarModel3d> {
        let points = wireframe.primitives.iter().map(|p| p.p).collect();
        Ok(CarModel3d {
            shape: ShapeModel::new(wireframe.clone(), camera, cell_size),
            volume: VolumeModel::new(points, camera, alpha)?,
            cell_size,
        })
    }

    /// The models for frames prepared with `params`: its HOG cell size,
    /// segment inset and volume ([`crate::VolumeHull`]).
    ///
    /// # Errors
    /// As [`CarModel3d::new`]; [`crate::Error::Hog`] for a negative or
    /// non-finite `segment_inset`.
    pub fn for_frames(
        wireframe: &Wireframe,
        camera: Camera,
        params: &crate::FrameParams,
    ) -> Result<CarModel3d> {
        let mut m =
            CarModel3d::new(wireframe, camera, params.cell_size, params.volume_hull.alpha())?;
        m.shape = m.shape.with_inset(params.segment_inset)?;
        Ok(m)
    }

    /// The HOG cell size the shape model was made for.
    pub fn shape_cell_size(&self) -> usize {
        self.cell_size
    }

    /// Number of primitives `M`.
    pub fn primitives(&self) -> usize {
        self.shape.wireframe().primitives.len()
    }
}
