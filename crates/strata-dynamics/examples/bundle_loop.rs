//! Repeats the per-control-step bundle (`compute_all_terms`, then J and J̇ of the task
//! frame) over a moving state, for instruction counts with
//! `valgrind --tool=callgrind` (run with two step counts and difference the totals to get
//! the cost of one bundle).
//!
//! `cargo run --release -p strata-dynamics --example bundle_loop -- planar6|panda [steps]`

use nalgebra::{DVector, Matrix6xX};
use std::hint::black_box;
use std::path::PathBuf;
use strata_dynamics::{
    builtin, compute_all_terms, frame_jacobian, frame_jacobian_dot, Data, Model, ReferenceFrame,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let robot = args.next().unwrap_or_else(|| "planar6".into());
    let steps: usize = args.next().map_or(1000, |s| s.parse().expect("steps"));
    let (model, frame) = match robot.as_str() {
        "planar6" => (builtin::paper_planar6(), "tcp"),
        "panda" => {
            let urdf = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../robots/third_party/panda/panda.urdf");
            let locks = [
                ("panda_finger_joint1".to_owned(), 0.0),
                ("panda_finger_joint2".to_owned(), 0.0),
            ];
            let model = Model::from_urdf_file_with_locks(&urdf, &locks).expect("Panda URDF");
            (model, "panda_hand")
        }
        other => panic!("unknown robot {other} (planar6 or panda)"),
    };
    let n = model.nv();
    let f = model.frame_index(frame).expect("task frame");
    let mut data = Data::new(&model);
    let (mut j, mut jd) = (Matrix6xX::zeros(n), Matrix6xX::zeros(n));
    let lwa = ReferenceFrame::LocalWorldAligned;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let q = DVector::from_fn(n, |i, _| 0.3 * (t + 0.5 * i as f64).sin());
        let qd = DVector::from_fn(n, |i, _| 0.3 * (t + 0.5 * i as f64).cos());
        compute_all_terms(&model, &mut data, black_box(&q), black_box(&qd)).unwrap();
        frame_jacobian(&model, &data, f, lwa, &mut j).unwrap();
        frame_jacobian_dot(&model, &data, f, lwa, &mut jd).unwrap();
        black_box((&data.mass_matrix, &data.coriolis_matrix, &j, &jd));
    }
}
