//! The mass matrix `M(q)` of eq. (1) of Dietrich et al. by the composite rigid body
//! algorithm.

use super::reduce::reduce_matrix;
use crate::data::Data;
use crate::model::Model;

pub(super) fn composite_inertias(model: &Model, data: &mut Data) {
    data.composite.copy_from_slice(&data.inertia_world);
    for i in (0..model.nbodies()).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let c = data.composite[i];
            data.composite[p].add_assign(&c);
        }
    }
}

/// Mass matrix `M(q)` by the composite rigid body algorithm, into `data.mass_matrix`
/// (with mimic joints, that of the constrained system).
pub fn crba(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    let n = model.nbodies();
    let mimic = model.has_mimic();
    let m = if mimic {
        data.ext.mass_matrix.as_mut_slice()
    } else {
        data.mass_matrix.as_mut_slice()
    };
    m.fill(0.0);
    for i in 0..n {
        let f = data.composite[i].mul_motion(&data.motion_subspace[i]);
        for &j in model.support(i) {
            let mij = data.motion_subspace[j].dot(&f);
            m[i + j * n] = mij;
            m[j + i * n] = mij;
        }
    }
    if mimic {
        reduce_matrix(model, &data.ext.mass_matrix, &mut data.mass_matrix, true);
    }
}
