use sb_sim::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mut cfg = SimConfig::default();
    cfg.gains = Gains::stiff_standing();
    cfg.dt = a[1].parse().unwrap(); cfg.solver_iterations = a[2].parse().unwrap();
    cfg.pd_mode = a[3].parse().unwrap(); cfg.decimation = 1; cfg.pgs_iterations = a[4].parse().unwrap();
    let model = RobotModel::load(default_urdf_path()).unwrap();
    let mut w = World::new(&model, &cfg, &SceneSpec::empty()).unwrap();
    println!("pairs at rest: {:?}", w.touching_pairs());
    let steps = (10.0 / cfg.dt) as usize;
    for i in 0..steps {
        w.step_physics();
        if (i + 1) % (steps / 5) == 0 {
            let j = w.joints();
            let l = w.link_pose("left_ankle_link").unwrap().translation;
            let r = w.link_pose("right_ankle_link").unwrap().translation;
            println!("t={:.1} z={:.4} q[2..5]={:.4?} tau[2..5]={:.2?} Lfoot={:.4?} Rfoot={:.4?}", w.time(), w.base().position.z, &j.q[2..5], &j.tau[2..5], l, r);
        }
    }
    println!("pairs: {:?}", w.touching_pairs());
}
