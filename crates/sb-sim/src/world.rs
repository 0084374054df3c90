//! One simulated world: the H1, the floor and a scene, stepped with PD control.

use rapier3d::prelude::*;

use crate::config::{PdMode, SimConfig};
use crate::error::{Result, SimError};
use crate::math::{projected_gravity, roll_pitch_yaw};
use crate::robot::h1::NUM_JOINTS;
use crate::robot::{Frame, RobotInstance, RobotModel};
use crate::scene::{ObjectKind, ObjectSpec, SceneSpec, Shape};
use crate::state::{BaseState, Contact, InitState, JointState};

/// Collider user-data tags: which robot body or scene object a collider belongs to.
const TAG_GROUND: u128 = 0;
const TAG_ROBOT: u128 = 1 << 32;
const TAG_OBJECT: u128 = 2 << 32;

/// A scene object inside a world. Markers have no body.
#[derive(Clone, Debug)]
pub struct Object {
    pub spec: ObjectSpec,
    pub body: Option<RigidBodyHandle>,
    /// Pose of a marker (bodies carry their own).
    marker_pose: Pose,
}

pub struct World {
    physics: PhysicsWorld,
    robot: RobotInstance,
    objects: Vec<Object>,
    cfg: SimConfig,
    torque_limit: [f32; NUM_JOINTS],
    q_target: [f32; NUM_JOINTS],
    tau: [f32; NUM_JOINTS],
    /// Net normal contact force per robot body and per scene object, from the last physics step.
    robot_contacts: Vec<Contact>,
    object_contacts: Vec<Contact>,
    time: f64,
    /// Pelvis height at which the soles touch the floor in the default pose.
    standing_height: f32,
}

impl World {
    pub fn new(model: &RobotModel, cfg: &SimConfig, scene: &SceneSpec) -> Result<Self> {
        cfg.validate()?;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let ip = &mut physics.integration_parameters;
        ip.dt = cfg.dt;
        ip.num_solver_iterations = cfg.solver_iterations;
        ip.num_internal_pgs_iterations = cfg.pgs_iterations;
        ip.friction_model = FrictionModel::Coulomb;

        let ground = physics.bodies.insert(RigidBodyBuilder::fixed());
        let floor = ColliderBuilder::new(SharedShape::halfspace(Vector::Z))
            .friction(cfg.friction)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .user_data(TAG_GROUND);
        physics.colliders.insert_with_parent(floor, ground, &mut physics.bodies);

        let robot = model.instantiate(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            cfg.friction,
            cfg.self_collisions,
        );
        for (&collider, &body) in &robot.collider_body {
            physics.colliders[collider].user_data = TAG_ROBOT | body as u128;
        }

        let mb = physics.multibody_joints.get_multibody_mut(robot.multibody).expect("robot multibody");
        // The free root gets a default angular damping: a drag no real robot has.
        for d in 0..6 {
            mb.damping_mut()[d] = 0.0;
        }
        // Stock rapier (benchmark builds without the [patch]) always integrates them implicitly.
        #[cfg(not(stock_rapier))]
        mb.set_implicit_coriolis(cfg.implicit_coriolis);
        let mut torque_limit = [0.0; NUM_JOINTS];
        for (k, j) in robot.joints.iter().enumerate() {
            let dof = mb.link(j.link_id).unwrap().assembly_id();
            mb.armature_mut()[dof] = cfg.armature;
            mb.damping_mut()[dof] = cfg.joint_damping;
            torque_limit[k] = cfg.torque_limit_factor * model.limits[k].effort;
            if cfg.pd_mode == PdMode::Motor {
                let data = &mut mb.link_mut(j.link_id).unwrap().joint.data;
                data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                // rapier reads stiffness = damping = 0 as an infinitely stiff motor (its `inv(0)`
                // is 0, so the constraint gets no compliance): a velocity lock up to the torque
                // limit. A joint with no gains must be unactuated, so it gets no motor force.
                let unactuated = cfg.gains.kp[k] == 0.0 && cfg.gains.kd[k] == 0.0;
                data.set_motor_max_force(JointAxis::AngX, if unactuated { 0.0 } else { torque_limit[k] });
            }
        }

        let num_bodies = robot.bodies.len();
        let mut world = Self {
            physics,
            robot,
            objects: vec![],
            cfg: cfg.clone(),
            torque_limit,
            q_target: cfg.gains.default_q,
            tau: [0.0; NUM_JOINTS],
            robot_contacts: vec![Contact::default(); num_bodies],
            object_contacts: vec![],
            time: 0.0,
            standing_height: 0.0,
        };
        for spec in &scene.objects {
            world.add_object(spec.clone())?;
        }
        world.standing_height = world.measure_standing_height();
        world.reset(&world.default_init_state());
        Ok(world)
    }

    fn add_object(&mut self, spec: ObjectSpec) -> Result<()> {
        let shape = match spec.shape {
            Shape::Cuboid { half_extents: h } if h.min_element() > 0.0 => SharedShape::cuboid(h.x, h.y, h.z),
            Shape::Sphere { radius } if radius > 0.0 => SharedShape::ball(radius),
            _ => return Err(SimError::Config(format!("object `{}` has a non-positive size", spec.name))),
        };
        let index = self.objects.len();
        let body = match spec.kind {
            ObjectKind::Marker => None,
            ObjectKind::Static | ObjectKind::Dynamic { .. } => {
                let builder = match spec.kind {
                    ObjectKind::Dynamic { mass } if mass > 0.0 => {
                        RigidBodyBuilder::dynamic().can_sleep(false).additional_mass(mass)
                    }
                    ObjectKind::Dynamic { .. } => {
                        return Err(SimError::Config(format!("object `{}` needs a positive mass", spec.name)))
                    }
                    _ => RigidBodyBuilder::fixed(),
                };
                let handle = self.physics.bodies.insert(builder.pose(spec.pose));
                let collider = ColliderBuilder::new(shape)
                    .density(0.0)
                    .friction(spec.friction)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .user_data(TAG_OBJECT | index as u128);
                self.physics.colliders.insert_with_parent(collider, handle, &mut self.physics.bodies);
                Some(handle)
            }
        };
        self.objects.push(Object { marker_pose: spec.pose, spec, body });
        self.object_contacts.push(Contact::default());
        Ok(())
    }

    // ---------------------------------------------------------------- configuration and reset

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    pub fn robot(&self) -> &RobotInstance {
        &self.robot
    }

    pub fn torque_limits(&self) -> &[f32; NUM_JOINTS] {
        &self.torque_limit
    }

    /// Pelvis height with the soles on the floor in the default pose (plus 1 mm of clearance).
    pub fn standing_height(&self) -> f32 {
        self.standing_height
    }

    /// Standing at the origin in the default pose, at rest.
    pub fn default_init_state(&self) -> InitState {
        InitState {
            base_position: Vector::new(0.0, 0.0, self.standing_height),
            base_rotation: Rotation::IDENTITY,
            base_linvel: Vector::ZERO,
            base_angvel: Vector::ZERO,
            q: self.cfg.gains.default_q,
            qd: [0.0; NUM_JOINTS],
        }
    }

    fn measure_standing_height(&mut self) -> f32 {
        let mut probe = self.default_init_state();
        probe.base_position = Vector::ZERO;
        self.reset(&probe);
        let mut lowest = f32::INFINITY;
        for &handle in self.robot.collider_body.keys() {
            let c = &self.physics.colliders[handle];
            let parent = &self.physics.bodies[c.parent().unwrap()];
            let pose = parent.position() * c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            lowest = lowest.min(c.shape().compute_aabb(&pose).mins.z);
        }
        -lowest + 0.001
    }

    /// Puts the robot into `init` without rebuilding anything; the PD target becomes `init.q`.
    pub fn reset(&mut self, init: &InitState) {
        let bodies = &mut self.physics.bodies;
        bodies[self.robot.root].set_position(Pose::from_parts(init.base_position, init.base_rotation), true);
        let mb = self.physics.multibody_joints.get_multibody_mut(self.robot.multibody).unwrap();
        let dofs: [usize; NUM_JOINTS] =
            std::array::from_fn(|k| mb.link(self.robot.joints[k].link_id).unwrap().assembly_id());
        let mut disp = vec![0.0; mb.ndofs()];
        for (k, j) in self.robot.joints.iter().enumerate() {
            disp[dofs[k]] = init.q[k] - mb.link(j.link_id).unwrap().joint.coords()[3];
        }
        mb.apply_displacements(&disp);
        let root_dynamic = bodies[self.robot.root].is_dynamic();
        let mut vel = mb.generalized_velocity_mut();
        vel.fill(0.0);
        if root_dynamic {
            for d in 0..3 {
                vel[d] = init.base_linvel[d];
                vel[3 + d] = init.base_angvel[d];
            }
        }
        for k in 0..NUM_JOINTS {
            vel[dofs[k]] = init.qd[k];
        }
        mb.forward_kinematics(bodies, true);
        // `update_rigid_bodies` moves the link bodies without flagging them as moved, so their
        // colliders would keep the old pose through the next step's collision detection (ghost
        // contacts where the robot was). `set_position` flags the move.
        for link in mb.links() {
            bodies[link.rigid_body_handle()].set_position(*link.local_to_world(), true);
        }
        mb.update_rigid_bodies(bodies, true);
        for (_, h) in &self.robot.bodies {
            let rb = &mut bodies[*h];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
            rb.reset_torques(true);
        }
        self.q_target = init.q;
        self.apply_motor_targets();
        self.tau = [0.0; NUM_JOINTS];
        self.robot_contacts.fill(Contact::default());
        self.object_contacts.fill(Contact::default());
        self.time = 0.0;
    }

    /// Moves a scene object (and stops it). Markers just move.
    pub fn set_object_pose(&mut self, index: usize, pose: Pose) {
        let obj = &mut self.objects[index];
        obj.marker_pose = pose;
        if let Some(h) = obj.body {
            let rb = &mut self.physics.bodies[h];
            rb.set_position(pose, true);
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
    }

    /// Sets a scene object's velocity (world frame).
    pub fn set_object_velocity(&mut self, index: usize, linvel: Vector, angvel: Vector) {
        if let Some(h) = self.objects[index].body {
            let rb = &mut self.physics.bodies[h];
            rb.set_linvel(linvel, true);
            rb.set_angvel(angvel, true);
        }
    }

    /// Pins the pelvis in place (true) or lets it float (false): for joint-level tests.
    pub fn set_base_fixed(&mut self, fixed: bool) {
        let kind = if fixed { RigidBodyType::Fixed } else { RigidBodyType::Dynamic };
        self.physics.bodies[self.robot.root].set_body_type(kind, true);
        let mb = self.physics.multibody_joints.get_multibody_mut(self.robot.multibody).unwrap();
        mb.forward_kinematics(&self.physics.bodies, true);
    }

    /// Overwrites the base velocity (world frame), e.g. for pushes.
    pub fn set_base_velocity(&mut self, linvel: Vector, angvel: Vector) {
        if !self.physics.bodies[self.robot.root].is_dynamic() {
            return;
        }
        let mb = self.physics.multibody_joints.get_multibody_mut(self.robot.multibody).unwrap();
        let mut vel = mb.generalized_velocity_mut();
        for d in 0..3 {
            vel[d] = linvel[d];
            vel[3 + d] = angvel[d];
        }
    }

    /// A constant external force (world frame, N) on the link that carries `frame`, at the link's
    /// centre of mass, in place of any set before; it lasts until replaced.
    pub fn set_link_force(&mut self, frame: Frame, force: Vector) {
        let body = &mut self.physics.bodies[self.robot.bodies[frame.body].1];
        body.reset_forces(false);
        body.add_force(force, true);
    }

    /// Adds `delta` kg to the pelvis (base-mass randomisation).
    pub fn set_base_added_mass(&mut self, delta: f32) {
        self.physics.bodies[self.robot.root].set_additional_mass(delta, true);
    }

    /// Friction coefficient of every robot collider.
    pub fn set_robot_friction(&mut self, friction: f32) {
        for &h in self.robot.collider_body.keys() {
            self.physics.colliders[h].set_friction(friction);
        }
    }

    // ---------------------------------------------------------------- control and stepping

    /// Sets the PD targets from a policy action: q* = q_default + action_scale · a.
    pub fn set_action(&mut self, action: &[f32]) -> Result<()> {
        check_finite("action", action, NUM_JOINTS)?;
        for k in 0..NUM_JOINTS {
            self.q_target[k] = self.cfg.gains.default_q[k] + self.cfg.action_scale * action[k];
        }
        self.apply_motor_targets();
        Ok(())
    }

    /// Sets the PD joint targets directly (rad).
    pub fn set_joint_targets(&mut self, q_target: &[f32]) -> Result<()> {
        check_finite("joint targets", q_target, NUM_JOINTS)?;
        self.q_target.copy_from_slice(q_target);
        self.apply_motor_targets();
        Ok(())
    }

    pub fn joint_targets(&self) -> &[f32; NUM_JOINTS] {
        &self.q_target
    }

    fn apply_motor_targets(&mut self) {
        if self.cfg.pd_mode != PdMode::Motor {
            return;
        }
        let mb = self.physics.multibody_joints.get_multibody_mut(self.robot.multibody).unwrap();
        let g = &self.cfg.gains;
        for (k, j) in self.robot.joints.iter().enumerate() {
            let data = &mut mb.link_mut(j.link_id).unwrap().joint.data;
            data.set_motor_position(JointAxis::AngX, self.q_target[k], g.kp[k], g.kd[k]);
        }
    }

    /// PD torque at the current joint state, clipped.
    fn pd_torques(&self) -> [f32; NUM_JOINTS] {
        let (q, qd) = self.joint_positions_velocities();
        let g = &self.cfg.gains;
        std::array::from_fn(|k| {
            let tau = g.kp[k] * (self.q_target[k] - q[k]) - g.kd[k] * qd[k];
            tau.clamp(-self.torque_limit[k], self.torque_limit[k])
        })
    }

    /// One physics step.
    pub fn step_physics(&mut self) {
        if self.cfg.pd_mode == PdMode::Explicit {
            self.tau = self.pd_torques();
            let bodies = &mut self.physics.bodies;
            for (_, h) in &self.robot.bodies {
                bodies[*h].reset_torques(false);
            }
            for (k, j) in self.robot.joints.iter().enumerate() {
                let axis = bodies[j.child].rotation() * j.axis_local;
                bodies[j.child].add_torque(axis * self.tau[k], false);
                bodies[j.parent].add_torque(-axis * self.tau[k], false);
            }
        }
        self.physics.step();
        if self.cfg.pd_mode == PdMode::Motor {
            // rapier does not report multibody motor impulses: re-evaluate the implicit PD law at
            // the end-of-step state, which is what the solver drove towards.
            self.tau = self.pd_torques();
        }
        self.time += self.cfg.dt as f64;
        self.collect_contacts();
    }

    /// `decimation` physics steps with the current targets.
    pub fn step_control(&mut self) {
        for _ in 0..self.cfg.decimation {
            self.step_physics();
        }
    }

    fn collect_contacts(&mut self) {
        self.robot_contacts.fill(Contact::default());
        self.object_contacts.fill(Contact::default());
        let inv_dt = 1.0 / self.cfg.dt;
        for pair in self.physics.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            // The solver pushes collider2 along the manifold normal and collider1 against it.
            let impulse = pair.total_impulse() * inv_dt;
            for (collider, force) in [(pair.collider1, -impulse), (pair.collider2, impulse)] {
                let tag = self.physics.colliders[collider].user_data;
                let index = (tag & 0xffff_ffff) as usize;
                match tag & !0xffff_ffff {
                    TAG_ROBOT => self.robot_contacts[index].force += force,
                    TAG_OBJECT => self.object_contacts[index].force += force,
                    _ => {}
                }
            }
        }
    }

    // ---------------------------------------------------------------- state readers

    pub fn time(&self) -> f64 {
        self.time
    }

    fn joint_positions_velocities(&self) -> ([f32; NUM_JOINTS], [f32; NUM_JOINTS]) {
        let mb = self.physics.multibody_joints.get_multibody(self.robot.multibody).unwrap();
        let vel = mb.generalized_velocity();
        let q = std::array::from_fn(|k| mb.link(self.robot.joints[k].link_id).unwrap().joint.coords()[3]);
        let qd = std::array::from_fn(|k| vel[mb.link(self.robot.joints[k].link_id).unwrap().assembly_id()]);
        (q, qd)
    }

    pub fn joints(&self) -> JointState {
        let (q, qd) = self.joint_positions_velocities();
        JointState { q, qd, tau: self.tau }
    }

    pub fn base(&self) -> BaseState {
        let rb = &self.physics.bodies[self.robot.root];
        let rotation = *rb.rotation();
        let mb = self.physics.multibody_joints.get_multibody(self.robot.multibody).unwrap();
        // The root's generalized velocity is its centre-of-mass velocity, valid right after a reset
        // (the body's own velocity is only refreshed by the next step).
        let (linvel_world, angvel_world) = if rb.is_dynamic() {
            let v = mb.generalized_velocity();
            (Vector::new(v[0], v[1], v[2]), Vector::new(v[3], v[4], v[5]))
        } else {
            (Vector::ZERO, Vector::ZERO)
        };
        let inv = rotation.inverse();
        BaseState {
            position: rb.translation(),
            rotation,
            linvel_world,
            angvel_world,
            linvel_body: inv * linvel_world,
            angvel_body: inv * angvel_world,
            projected_gravity: projected_gravity(rotation),
            rpy: roll_pitch_yaw(rotation),
        }
    }

    /// Looks up a link or frame once; use the result with [`World::frame_pose`] in hot loops.
    pub fn frame(&self, name: &str) -> Result<Frame> {
        self.robot.frame(name)
    }

    pub fn frame_pose(&self, frame: Frame) -> Pose {
        let body = self.robot.bodies[frame.body].1;
        self.physics.bodies[body].position() * frame.offset
    }

    /// World pose of a named link or frame (wrists, ankles, knees, torso, ...).
    pub fn link_pose(&self, name: &str) -> Result<Pose> {
        Ok(self.frame_pose(self.frame(name)?))
    }

    /// Linear velocity of a named link's frame origin, world frame.
    pub fn frame_linvel(&self, frame: Frame) -> Vector {
        let body = &self.physics.bodies[self.robot.bodies[frame.body].1];
        body.velocity_at_point((body.position() * frame.offset).translation)
    }

    /// Net normal contact force on a robot link during the last physics step.
    pub fn link_contact(&self, frame: Frame) -> Contact {
        self.robot_contacts[frame.body]
    }

    /// Contacts of every robot body (same order as `robot().bodies`).
    pub fn robot_contacts(&self) -> &[Contact] {
        &self.robot_contacts
    }

    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// The scene's movable object (its first dynamic one: the BoxPush cube), if any.
    pub fn movable_object(&self) -> Option<usize> {
        self.objects.iter().position(|o| matches!(o.spec.kind, ObjectKind::Dynamic { .. }))
    }

    /// The scene's markers, in scene order (an env moves them to its goal's marker points).
    pub fn markers(&self) -> impl Iterator<Item = usize> + '_ {
        self.objects.iter().enumerate().filter(|(_, o)| o.spec.kind == ObjectKind::Marker).map(|(i, _)| i)
    }

    pub fn object_index(&self, name: &str) -> Result<usize> {
        self.objects.iter().position(|o| o.spec.name == name).ok_or_else(|| SimError::UnknownLink(name.to_string()))
    }

    pub fn object_pose(&self, index: usize) -> Pose {
        let o = &self.objects[index];
        o.body.map_or(o.marker_pose, |h| *self.physics.bodies[h].position())
    }

    pub fn object_linvel(&self, index: usize) -> Vector {
        self.objects[index].body.map_or(Vector::ZERO, |h| self.physics.bodies[h].linvel())
    }

    pub fn object_contact(&self, index: usize) -> Contact {
        self.object_contacts[index]
    }

    /// Pairs of colliders touching right now, by body or object name (ground = "ground").
    ///
    /// Pairs the solver ignores (robot links joined by a joint, or any two links when
    /// self-collisions are off) are left out: a physics step drops them itself, but the
    /// collision-only pass of [`World::update_contacts`] does not know the joints and keeps them.
    pub fn touching_pairs(&self) -> Vec<(String, String)> {
        let name = |c: ColliderHandle| {
            let tag = self.physics.colliders[c].user_data;
            let i = (tag & 0xffff_ffff) as usize;
            match tag & !0xffff_ffff {
                TAG_ROBOT => self.robot.bodies[i].0.clone(),
                TAG_OBJECT => self.objects[i].spec.name.clone(),
                _ => "ground".to_string(),
            }
        };
        let mbs = &self.physics.multibody_joints;
        let ignored_by_solver = |c1: ColliderHandle, c2: ColliderHandle| {
            let (Some(b1), Some(b2)) = (self.physics.colliders[c1].parent(), self.physics.colliders[c2].parent())
            else {
                return false;
            };
            match (mbs.rigid_body_link(b1), mbs.rigid_body_link(b2)) {
                (Some(l1), Some(l2)) if l1.multibody == l2.multibody => {
                    !mbs.get_multibody(l1.multibody).is_none_or(|mb| mb.self_contacts_enabled())
                        || mbs.joint_between(b1, b2).is_some_and(|(_, _, link)| !link.joint.data.contacts_enabled)
                }
                _ => false,
            }
        };
        self.physics
            .narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact() && !ignored_by_solver(p.collider1, p.collider2))
            .map(|p| (name(p.collider1), name(p.collider2)))
            .collect()
    }

    /// Kinetic energy of the robot, J (a blow-up detector).
    pub fn robot_kinetic_energy(&self) -> f32 {
        self.robot
            .bodies
            .iter()
            .map(|(_, h)| {
                let rb = &self.physics.bodies[*h];
                let mp = &rb.mass_properties().local_mprops;
                let w = (rb.rotation() * mp.principal_inertia_local_frame).inverse() * rb.angvel();
                0.5 * rb.mass() * rb.linvel().length_squared() + 0.5 * w.dot(mp.principal_inertia() * w)
            })
            .sum()
    }

    /// Direct access for tools that need rapier itself (viewers, studies).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// Re-runs collision detection without stepping (after a reset, to query contacts at rest).
    pub fn update_contacts(&mut self) {
        self.physics.detect_collisions(&(), &());
    }
}

fn check_finite(what: &'static str, v: &[f32], expected: usize) -> Result<()> {
    if v.len() != expected {
        return Err(SimError::Length { what, expected, got: v.len() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SimError::NonFinite { what, index }),
        None => Ok(()),
    }
}
