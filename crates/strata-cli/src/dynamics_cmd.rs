//! `strata dynamics`: the dynamics of any URDF (or built-in robot) at given states,
//! as JSON, so that other tools (the Pinocchio cross-check) can compare.

use clap::Args;
use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::PathBuf;
use strata_dynamics::{self as dyn_, builtin, Data, Model, ReferenceFrame};

/// Arguments of `strata dynamics`.
#[derive(Args, Debug)]
pub struct DynamicsArgs {
    /// URDF file of the robot (fixed base). Without it, the built-in robot is used.
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Built-in robot to use when no URDF is given.
    #[arg(long, default_value = "paper-planar6", value_parser = ["paper-planar6"])]
    builtin: String,
    /// Lock a joint at a position (repeatable): JOINT=VALUE.
    #[arg(long = "lock", value_name = "JOINT=VALUE")]
    locks: Vec<String>,
    /// Gravity vector gx,gy,gz in world coordinates (default: the model's own;
    /// (0,0,-9.81) for URDF robots, zero for the built-in planar robot).
    #[arg(long, value_name = "GX,GY,GZ", allow_hyphen_values = true)]
    gravity: Option<String>,
    /// JSON file `{"states": [{"q": [...], "qd": [...], "qdd": [...]}], "frames": [...]}`.
    /// Without it, one state is evaluated: q0 of the built-in robot (zeros for a URDF),
    /// zero velocity and acceleration.
    #[arg(long)]
    states: Option<PathBuf>,
    /// Frame to report J, J̇ and placement for (repeatable; adds to the states file's).
    #[arg(long = "frame", value_name = "NAME")]
    frames: Vec<String>,
    /// Print the joint names in the order of q, one per line, and exit (mimic joints,
    /// which move with their source, are not coordinates of q).
    #[arg(long)]
    list_joints: bool,
    /// Print the frame names, one per line, and exit.
    #[arg(long)]
    list_frames: bool,
    /// Write the JSON here instead of standard output.
    #[arg(long, short)]
    output: Option<PathBuf>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StatesFile {
    states: Vec<StateIn>,
    #[serde(default)]
    frames: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StateIn {
    q: Vec<f64>,
    #[serde(default)]
    qd: Option<Vec<f64>>,
    #[serde(default)]
    qdd: Option<Vec<f64>>,
}

fn parse_locks(locks: &[String]) -> Result<Vec<(String, f64)>, String> {
    locks
        .iter()
        .map(|s| {
            let (name, value) = s
                .split_once('=')
                .ok_or_else(|| format!("--lock '{s}': expected JOINT=VALUE"))?;
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| format!("--lock '{s}': '{value}' is not a number"))?;
            Ok((name.trim().to_owned(), v))
        })
        .collect()
}

fn parse_gravity(s: &str) -> Result<Vector3<f64>, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "--gravity '{s}': expected three comma-separated numbers"
        ));
    }
    let mut g = Vector3::zeros();
    for (k, p) in parts.iter().enumerate() {
        g[k] = p
            .trim()
            .parse()
            .map_err(|_| format!("--gravity '{s}': '{p}' is not a number"))?;
    }
    Ok(g)
}

fn matrix_json(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn jac_json(m: &Matrix6xX<f64>) -> Value {
    Value::Array(
        (0..6)
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn vector_json(v: &DVector<f64>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

fn to_vector(what: &str, k: usize, v: Option<&Vec<f64>>, n: usize) -> Result<DVector<f64>, String> {
    match v {
        None => Ok(DVector::zeros(n)),
        Some(v) if v.len() == n => Ok(DVector::from_column_slice(v)),
        Some(v) => Err(format!(
            "state {}: '{what}' has {} entries, the robot has {n} joints (see --list-joints)",
            k + 1,
            v.len()
        )),
    }
}

fn load_model(args: &DynamicsArgs) -> Result<(Model, DVector<f64>), String> {
    let locks = parse_locks(&args.locks)?;
    let (mut model, q0) = match &args.urdf {
        Some(path) => {
            let m = Model::from_urdf_file_with_locks(path, &locks).map_err(|e| match e {
                dyn_::DynamicsError::LockedFollower {
                    ref source_joint, ..
                } => {
                    format!("{}: {e} (--lock {source_joint}=VALUE)", path.display())
                }
                e => e.to_string(),
            })?;
            let n = m.nv();
            (m, DVector::zeros(n))
        }
        None => {
            if !locks.is_empty() {
                return Err("--lock needs --urdf".into());
            }
            (
                builtin::paper_planar6(),
                DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0),
            )
        }
    };
    if let Some(g) = &args.gravity {
        model
            .set_gravity(parse_gravity(g)?)
            .map_err(|e| e.to_string())?;
    }
    Ok((model, q0))
}

/// Runs the command.
pub fn run(args: &DynamicsArgs) -> Result<(), String> {
    let (model, q0) = load_model(args)?;
    if args.list_joints || args.list_frames {
        let mut out = std::io::stdout().lock();
        if args.list_joints {
            for name in model.joint_names() {
                writeln!(out, "{name}").map_err(|e| e.to_string())?;
            }
        }
        if args.list_frames {
            for f in model.frames() {
                writeln!(out, "{}", f.name).map_err(|e| e.to_string())?;
            }
        }
        return Ok(());
    }
    let n = model.nv();
    let (states, mut frame_names) = match &args.states {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
            let file: StatesFile =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            let mut states = Vec::with_capacity(file.states.len());
            for (k, s) in file.states.iter().enumerate() {
                states.push((
                    to_vector("q", k, Some(&s.q), n)?,
                    to_vector("qd", k, s.qd.as_ref(), n)?,
                    to_vector("qdd", k, s.qdd.as_ref(), n)?,
                ));
            }
            (states, file.frames)
        }
        None => {
            let default_frames = if args.urdf.is_none() {
                vec![builtin::PAPER_PLANAR6_TCP.to_owned()]
            } else {
                Vec::new()
            };
            (
                vec![(q0, DVector::zeros(n), DVector::zeros(n))],
                default_frames,
            )
        }
    };
    for f in &args.frames {
        if !frame_names.contains(f) {
            frame_names.push(f.clone());
        }
    }
    let frame_ids: Vec<usize> = frame_names
        .iter()
        .map(|f| {
            model.frame_index(f).map_err(|e| {
                let mut names: Vec<&str> = model.frames().iter().map(|f| f.name.as_str()).collect();
                names.sort_unstable();
                names.dedup();
                format!("{e} (frames: {})", names.join(", "))
            })
        })
        .collect::<Result<_, _>>()?;

    let mut data = Data::new(&model);
    let mut jac = Matrix6xX::zeros(n);
    let mut out_states = Vec::with_capacity(states.len());
    for (k, (q, qd, qdd)) in states.iter().enumerate() {
        let ctx = |e: dyn_::DynamicsError| format!("state {}: {e}", k + 1);
        dyn_::update_kinematics(&model, &mut data, q, qd).map_err(ctx)?;
        dyn_::crba(&model, &mut data);
        dyn_::mass_matrix_derivative(&model, &mut data);
        dyn_::gravity_torque(&model, &mut data);
        dyn_::rnea(&model, &mut data, qdd).map_err(ctx)?;
        let mut frames = Map::new();
        for (name, &id) in frame_names.iter().zip(&frame_ids) {
            dyn_::frame_jacobian(
                &model,
                &data,
                id,
                ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .map_err(ctx)?;
            let j = jac_json(&jac);
            dyn_::frame_jacobian_dot(
                &model,
                &data,
                id,
                ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .map_err(ctx)?;
            let placement = dyn_::frame_placement(&model, &data, id).homogeneous();
            frames.insert(
                name.clone(),
                json!({"J": j, "Jdot": jac_json(&jac), "placement": placement}),
            );
        }
        out_states.push(json!({
            "q": vector_json(q),
            "qd": vector_json(qd),
            "qdd": vector_json(qdd),
            "M": matrix_json(&data.mass_matrix),
            "C": matrix_json(&data.coriolis_matrix),
            "Mdot": matrix_json(&data.mass_matrix_dot),
            "g": vector_json(&data.gravity_torque),
            "rnea": vector_json(&data.tau),
            "kinetic": dyn_::kinetic_energy(&model, &data),
            "potential": dyn_::potential_energy(&model, &data),
            "frames": Value::Object(frames),
        }));
    }
    let g = model.gravity();
    let mimic: Vec<Value> = model
        .mimic_joints()
        .map(|(joint, source, multiplier, offset)| {
            json!({"joint": joint, "source": source, "multiplier": multiplier, "offset": offset})
        })
        .collect();
    let doc = json!({
        "robot": model.name(),
        "joints": model.joint_names().collect::<Vec<_>>(),
        "mimic": mimic,
        "frames": frame_names,
        "gravity": [g.x, g.y, g.z],
        "states": out_states,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
    match &args.output {
        Some(path) => std::fs::write(path, text + "\n")
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?,
        None => println!("{text}"),
    }
    Ok(())
}
