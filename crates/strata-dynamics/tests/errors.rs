//! Invalid input gives the right error, with a message naming the file and the element,
//! and never a panic.

use nalgebra::{DVector, Matrix6xX, Vector3};
use std::path::PathBuf;
use strata_dynamics::{
    builtin, forward_dynamics, frame_jacobian, frame_jacobian_dot, rnea, update_kinematics, Data,
    DynamicsError, JointKind, LinkInertial, Model, ReferenceFrame, RobotBuilder, Transform,
};

/// Writes `body` (the inside of `<robot>`) as `<name>.urdf` in a scratch directory.
fn write_urdf(name: &str, body: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("strata-dynamics-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.urdf"));
    let xml = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n{body}\n</robot>\n");
    std::fs::write(&path, xml).unwrap();
    path
}

const INERTIAL: &str = r#"<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1.0"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn link(name: &str) -> String {
    format!("<link name=\"{name}\">{INERTIAL}</link>")
}

fn link_with(name: &str, inertial: &str) -> String {
    format!("<link name=\"{name}\"><inertial>{inertial}</inertial></link>")
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
  <origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
    )
}

/// A valid two-link arm, for reference.
fn arm() -> String {
    [
        "<link name=\"base\"/>".to_owned(),
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "a"),
        joint("j2", "revolute", "a", "b"),
    ]
    .concat()
}

/// Loads `body` and expects a `DynamicsError::Urdf` naming the file and `element`, with
/// a reason containing `reason`.
fn expect_urdf_error(name: &str, body: &str, element: &str, reason: &str) {
    expect_urdf_error_locked(name, body, &[], element, reason);
}

fn expect_urdf_error_locked(
    name: &str,
    body: &str,
    locks: &[(String, f64)],
    element: &str,
    reason: &str,
) {
    let path = write_urdf(name, body);
    let err = Model::from_urdf_file_with_locks(&path, locks).expect_err(name);
    let msg = err.to_string();
    match &err {
        DynamicsError::Urdf {
            file,
            element: el,
            reason: why,
        } => {
            assert!(
                file.ends_with(&format!("{name}.urdf")),
                "{name}: file {file}"
            );
            assert!(
                el.contains(element),
                "{name}: element '{el}', want '{element}'"
            );
            assert!(
                why.contains(reason),
                "{name}: reason '{why}', want '{reason}'"
            );
        }
        other => panic!("{name}: expected a URDF error, got {other:?}"),
    }
    assert!(
        msg.contains(&format!("{name}.urdf")) && msg.contains(element),
        "{msg}"
    );
}

#[test]
fn valid_reference_file_loads() {
    let model = Model::from_urdf_file(write_urdf("valid_arm", &arm())).unwrap();
    assert_eq!(model.nv(), 2);
}

#[test]
fn missing_file() {
    let err = Model::from_urdf_file("/nonexistent/strata/robot.urdf").unwrap_err();
    assert!(
        matches!(&err, DynamicsError::Urdf { file, .. } if file.contains("/nonexistent/strata/robot.urdf"))
    );
}

#[test]
fn malformed_xml() {
    // `write_urdf` puts `body` on line 3 (after the declaration and `<robot>`).
    let body = "<link name=\"base\"><link name=\"a\"></link>"; // unclosed <link>
                                                               // The unclosed <link> shows at `</robot>`, line 4.
    expect_urdf_error("bad_xml", body, "line 4, column 8", "not well-formed XML");
    expect_urdf_error(
        "not_a_number",
        &arm().replace("value=\"1.0\"", "value=\"heavy\""),
        "<robot>",
        "cannot parse",
    );
    expect_urdf_error(
        "unknown_type_name",
        &arm().replace("\"revolute\"", "\"banana\""),
        "<robot>",
        "cannot parse",
    );
}

/// Every file that is not well-formed XML is rejected with the line and column of the
/// fault, also where the fault is inside elements Strata does not read.
#[test]
fn xml_faults_have_a_line_and_column() {
    let visual = |inner: &str| {
        format!(
            "{}\n<link name=\"c\">\n  <visual>{inner}</visual>\n</link>",
            arm()
        )
    };
    let cases = [
        // Mismatched tags inside a <visual> (ignored by the dynamics).
        (
            "mismatched",
            visual("<geometry><box size=\"1 1 1\"></geometry>"),
        ),
        (
            "duplicate_attribute",
            visual("<material name=\"a\" name=\"b\"/>"),
        ),
        ("unquoted_attribute", visual("<material name=a/>")),
        ("undefined_entity", visual("&nbsp;")),
        ("stray_lt", visual("a < b")),
    ];
    for (name, body) in cases {
        let path = write_urdf(name, &body);
        let text = std::fs::read_to_string(&path).unwrap();
        let line = 1 + text.lines().position(|l| l.contains("<visual>")).unwrap();
        let err = Model::from_urdf_file(&path).unwrap_err();
        let DynamicsError::Urdf {
            element, reason, ..
        } = &err
        else {
            panic!("{name}: {err:?}");
        };
        assert!(
            element.starts_with(&format!("line {line}, column ")),
            "{name}: {err}"
        );
        assert!(reason.starts_with("not well-formed XML: "), "{name}: {err}");
    }
    // Text after the root element.
    let xml = "<?xml version=\"1.0\"?>\n<robot name=\"r\"><link name=\"a\"/></robot>\n<robot/>\n";
    let err = strata_dynamics::urdf::description_from_urdf_str(xml, "two_roots").unwrap_err();
    assert!(
        err.to_string().contains("two_roots: line 3, column"),
        "{err}"
    );
}

#[test]
fn negative_mass() {
    let body = arm().replace(
        &link("b"),
        &link_with(
            "b",
            r#"<mass value="-2.0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        ),
    );
    expect_urdf_error(
        "negative_mass",
        &body,
        "link 'b' <inertial>",
        "negative mass",
    );
}

#[test]
fn inertia_not_positive_semidefinite() {
    let body = arm().replace(
        &link("b"),
        &link_with(
            "b",
            r#"<mass value="2.0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="-0.01" iyz="0" izz="0.01"/>"#,
        ),
    );
    expect_urdf_error(
        "non_psd_inertia",
        &body,
        "link 'b' <inertial>",
        "not positive semi-definite",
    );
    // Off-diagonal terms that make it indefinite.
    let body = arm().replace(
        &link("a"),
        &link_with(
            "a",
            r#"<mass value="2.0"/>
        <inertia ixx="0.01" ixy="0.05" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        ),
    );
    expect_urdf_error(
        "indefinite_inertia",
        &body,
        "link 'a' <inertial>",
        "not positive semi-definite",
    );
}

#[test]
fn triangle_inequality_violation() {
    let body = arm().replace(
        &link("b"),
        &link_with(
            "b",
            r#"<mass value="2.0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/>"#,
        ),
    );
    expect_urdf_error(
        "triangle",
        &body,
        "link 'b' <inertial>",
        "triangle inequality",
    );
}

#[test]
fn nan_and_infinity_in_the_file() {
    let body = arm().replace(
        &link("b"),
        &link_with(
            "b",
            r#"<mass value="NaN"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        ),
    );
    expect_urdf_error("nan_mass", &body, "link 'b' <inertial>", "non-finite");
    let body = arm().replace(
        &link("a"),
        &link_with(
            "a",
            r#"<mass value="1"/>
        <inertia ixx="inf" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#,
        ),
    );
    expect_urdf_error("inf_inertia", &body, "link 'a' <inertial>", "non-finite");
    let body = arm().replacen("<origin xyz=\"0 0.1 0\"", "<origin xyz=\"0 nan 0\"", 1);
    expect_urdf_error(
        "nan_joint_origin",
        &body,
        "joint 'j1'",
        "non-finite <origin>",
    );
    let body = arm().replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 NaN 1\"/>", 2);
    expect_urdf_error("nan_axis", &body, "joint 'j1'", "<axis>");
    let body = arm().replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1);
    expect_urdf_error("zero_axis", &body, "joint 'j1'", "<axis>");
}

#[test]
fn unsupported_joint_types() {
    for kind in ["floating", "planar", "spherical"] {
        let body = arm().replace(
            &joint("j2", "revolute", "a", "b"),
            &joint("j2", kind, "a", "b"),
        );
        expect_urdf_error(
            &format!("joint_{kind}"),
            &body,
            "joint 'j2'",
            "not supported",
        );
    }
}

#[test]
fn locked_mimic_joint_needs_its_source_locked() {
    let mimic = joint("j2", "revolute", "a", "b").replace(
        "</joint>",
        "<mimic joint=\"j1\" multiplier=\"1\" offset=\"0\"/></joint>",
    );
    let body = arm().replace(&joint("j2", "revolute", "a", "b"), &mimic);
    let path = write_urdf("mimic", &body);
    // Free, it follows j1; locked alone, it is an error naming what to lock instead.
    assert_eq!(Model::from_urdf_file(&path).unwrap().nv(), 1);
    let err = Model::from_urdf_file_with_locks(&path, &[("j2".to_owned(), 0.3)]).unwrap_err();
    assert!(
        matches!(err, DynamicsError::LockedFollower { .. })
            && err.to_string().contains("lock 'j1'"),
        "{err}"
    );
}

#[test]
fn loops_and_two_parents() {
    let two_parents = [arm(), link("c"), joint("j3", "revolute", "c", "b")].concat();
    let two_parents = two_parents.replace(
        &joint("j3", "revolute", "c", "b"),
        &[
            joint("j3", "revolute", "a", "c"),
            joint("j4", "revolute", "c", "b"),
        ]
        .concat(),
    );
    expect_urdf_error(
        "two_parents",
        &two_parents,
        "joint 'j4'",
        "already has parent joint 'j2'",
    );
    // The root is part of a cycle: no root at all.
    let cycle = [arm(), joint("j0", "revolute", "b", "base")].concat();
    expect_urdf_error("cycle_through_root", &cycle, "robot", "loop");
    // A cycle hanging apart from the tree.
    let island = [
        arm(),
        link("c"),
        link("d"),
        joint("jc", "revolute", "c", "d"),
        joint("jd", "revolute", "d", "c"),
    ]
    .concat();
    expect_urdf_error(
        "cycle_island",
        &island,
        "robot",
        "not connected to the root",
    );
    // A joint from a link to itself.
    let selfloop = [arm(), joint("js", "revolute", "b", "b")].concat();
    expect_urdf_error("self_loop", &selfloop, "joint 'js'", "already has parent");
}

#[test]
fn several_roots() {
    let body = [arm(), link("floating_box")].concat();
    expect_urdf_error(
        "several_roots",
        &body,
        "robot",
        "several root links (base, floating_box)",
    );
}

#[test]
fn unknown_link() {
    let body = [arm(), joint("j3", "revolute", "b", "ghost")].concat();
    expect_urdf_error(
        "unknown_child",
        &body,
        "joint 'j3'",
        "unknown child link 'ghost'",
    );
    let body = [arm(), link("c"), joint("j3", "revolute", "phantom", "c")].concat();
    expect_urdf_error(
        "unknown_parent",
        &body,
        "joint 'j3'",
        "unknown parent link 'phantom'",
    );
}

#[test]
fn duplicate_names() {
    let body = [arm(), link("b")].concat();
    expect_urdf_error("duplicate_link", &body, "link 'b'", "duplicate");
    let body = [arm(), link("c"), joint("j2", "revolute", "b", "c")].concat();
    expect_urdf_error("duplicate_joint", &body, "joint 'j2'", "duplicate");
}

#[test]
fn unknown_lock_name() {
    let path = write_urdf("unknown_lock", &arm());
    let err = Model::from_urdf_file_with_locks(&path, &[("elbow".to_owned(), 0.0)]).unwrap_err();
    assert_eq!(
        err,
        DynamicsError::UnknownName {
            kind: "joint",
            name: "elbow".to_owned()
        }
    );
    assert!(err.to_string().contains("'elbow'"));
    expect_urdf_error_locked(
        "nan_lock",
        &arm(),
        &[("j1".to_owned(), f64::NAN)],
        "joint 'j1'",
        "non-finite lock",
    );
    let fixed = arm().replacen("\"revolute\"", "\"fixed\"", 1);
    expect_urdf_error_locked(
        "lock_fixed",
        &fixed,
        &[("j1".to_owned(), 0.0)],
        "joint 'j1'",
        "fixed",
    );
}

#[test]
fn joint_moving_only_massless_links() {
    let body = [
        arm(),
        "<link name=\"sensor\"/>".to_owned(),
        joint("j3", "revolute", "b", "sensor"),
    ]
    .concat();
    expect_urdf_error("massless_leaf", &body, "joint 'j3'", "massless");
    // Massless through a fixed joint, too.
    let body = [
        arm(),
        "<link name=\"s1\"/><link name=\"s2\"/>".to_owned(),
        joint("j3", "prismatic", "b", "s1"),
        joint("j4", "fixed", "s1", "s2"),
    ]
    .concat();
    expect_urdf_error("massless_subtree", &body, "joint 'j3'", "massless");
    // All locked or fixed: nothing moves.
    let path = write_urdf("all_locked", &arm());
    let locks = [("j1".to_owned(), 0.0), ("j2".to_owned(), 0.0)];
    let err = Model::from_urdf_file_with_locks(&path, &locks).unwrap_err();
    assert!(
        matches!(err, DynamicsError::Urdf { ref reason, .. } if reason.contains("no moving joints")),
        "{err}"
    );
    // Point mass on the axis: no inertia about it.
    let body = [
        "<link name=\"base\"/>".to_owned(),
        r#"<link name="rod"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>
           <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#
            .to_owned(),
        joint("spin", "continuous", "base", "rod"),
    ]
    .concat();
    expect_urdf_error(
        "mass_on_axis",
        &body,
        "joint 'spin'",
        "no inertia about its axis",
    );
}

#[test]
fn textures_and_links_without_inertial_load() {
    let body = [
        "<material name=\"skin\"><color rgba=\"1 1 1 1\"/><texture/></material>".to_owned(),
        "<link name=\"base\"><visual><geometry><box size=\"1 1 1\"/></geometry><material name=\"skin\"><texture/></material></visual></link>".to_owned(),
        r#"<link name="a"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
            <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
            <visual><geometry><mesh filename="package://x/a.stl"/></geometry>
            <material name="m"><texture filename="wood.png"/></material></visual></link>"#.to_owned(),
        "<link name=\"tool\"/>".to_owned(),
        joint("j1", "revolute", "base", "a"),
        joint("tool_joint", "fixed", "a", "tool"),
    ]
    .concat();
    let model = Model::from_urdf_file(write_urdf("textures", &body)).unwrap();
    assert_eq!(model.nv(), 1);
    assert!(model.frame_index("tool").is_ok());
    assert!(model.frame_index("base").is_ok());
}

fn planar() -> (Model, Data) {
    let model = builtin::paper_planar6();
    let data = Data::new(&model);
    (model, data)
}

#[test]
fn wrong_vector_lengths() {
    let (model, mut data) = planar();
    let (ok, long, short) = (DVector::zeros(6), DVector::zeros(7), DVector::zeros(0));
    let dim = |what: &'static str, got| DynamicsError::Dimension {
        what,
        expected: 6,
        got,
    };
    assert_eq!(
        update_kinematics(&model, &mut data, &long, &ok),
        Err(dim("q", 7))
    );
    assert_eq!(
        update_kinematics(&model, &mut data, &ok, &short),
        Err(dim("qd", 0))
    );
    update_kinematics(&model, &mut data, &ok, &ok).unwrap();
    assert_eq!(rnea(&model, &mut data, &long), Err(dim("qdd", 7)));
    assert_eq!(
        forward_dynamics(&model, &mut data, &short),
        Err(dim("tau", 0))
    );
    let tcp = model.frame_index("tcp").unwrap();
    let mut j = Matrix6xX::zeros(5);
    let err = frame_jacobian(&model, &data, tcp, ReferenceFrame::Local, &mut j).unwrap_err();
    assert!(matches!(
        err,
        DynamicsError::Dimension {
            expected: 6,
            got: 5,
            ..
        }
    ));
    let err = frame_jacobian_dot(&model, &data, tcp, ReferenceFrame::World, &mut j).unwrap_err();
    assert!(matches!(
        err,
        DynamicsError::Dimension {
            expected: 6,
            got: 5,
            ..
        }
    ));
    let mut j = Matrix6xX::zeros(6);
    let bad = model.frames().len();
    let err = frame_jacobian(&model, &data, bad, ReferenceFrame::Local, &mut j).unwrap_err();
    assert!(matches!(err, DynamicsError::Dimension { .. }));
    assert!(err.to_string().contains("frame index"));
    assert!(dim("q", 7).to_string().contains("q: expected 6, got 7"));
}

#[test]
fn non_finite_state() {
    let (model, mut data) = planar();
    let ok = DVector::zeros(6);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut v = DVector::zeros(6);
        v[3] = bad;
        let nf = |what| Err(DynamicsError::NonFinite { what });
        assert_eq!(update_kinematics(&model, &mut data, &v, &ok), nf("q"));
        assert_eq!(update_kinematics(&model, &mut data, &ok, &v), nf("qd"));
        update_kinematics(&model, &mut data, &ok, &ok).unwrap();
        assert_eq!(rnea(&model, &mut data, &v), nf("qdd"));
        assert_eq!(forward_dynamics(&model, &mut data, &v), nf("tau"));
    }
    let mut m = model.clone();
    assert_eq!(
        m.set_gravity(Vector3::new(0.0, f64::NAN, 0.0)),
        Err(DynamicsError::NonFinite { what: "gravity" })
    );
}

#[test]
fn singular_mass_matrix_in_forward_dynamics() {
    // A point mass that lies on the first axis when the second joint is at π/2: the
    // model is valid (M is regular at q = 0) but M is singular there.
    let desc = RobotBuilder::new("degenerate")
        .link("base", None)
        .link("l1", None)
        .link(
            "l2",
            Some(LinkInertial::point_mass(1.0, Vector3::new(0.0, 1.0, 0.0))),
        )
        .joint(
            "yaw",
            JointKind::Revolute { axis: Vector3::z() },
            "base",
            "l1",
            Transform::identity(),
        )
        .joint(
            "roll",
            JointKind::Revolute { axis: Vector3::x() },
            "l1",
            "l2",
            Transform::identity(),
        )
        .build();
    let model = Model::from_description(&desc).unwrap();
    let mut data = Data::new(&model);
    let q = DVector::from_vec(vec![0.3, std::f64::consts::FRAC_PI_2]);
    update_kinematics(&model, &mut data, &q, &DVector::zeros(2)).unwrap();
    let err = forward_dynamics(&model, &mut data, &DVector::zeros(2)).unwrap_err();
    assert_eq!(err, DynamicsError::SingularMassMatrix { pivot: 0 });
    assert!(err.to_string().contains("joint index 0"));
    // The output is zero, never NaN.
    assert!(data.qdd.iter().all(|&x| x == 0.0));
}

#[test]
fn builder_errors_name_the_element() {
    let desc = RobotBuilder::new("bad")
        .link("base", None)
        .link("a", Some(LinkInertial::point_mass(-1.0, Vector3::zeros())))
        .joint(
            "j",
            JointKind::Prismatic { axis: Vector3::x() },
            "base",
            "a",
            Transform::identity(),
        )
        .build();
    let err = Model::from_description(&desc).unwrap_err();
    assert!(
        matches!(&err, DynamicsError::InvalidModel { element, .. } if element == "link 'a' <inertial>"),
        "{err}"
    );
    let empty = RobotBuilder::new("empty").build();
    assert!(matches!(
        Model::from_description(&empty),
        Err(DynamicsError::InvalidModel { .. })
    ));
}
