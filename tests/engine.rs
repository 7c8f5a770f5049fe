//! Validation of the rapier engine against independent references.

use bikecheck::bicycle::presets;
use bikecheck::engine::*;

fn run(init: InitialState, s: EngineSettings, t_end: f64, steer: SteerInput) -> Vec<EngineState> {
    let b = presets::benchmark();
    let mut e = Engine::new(&b, &s, &init).expect("engine");
    e.set_steer(steer);
    let mut out = vec![e.state()];
    let n = (t_end / s.dt).round() as usize;
    for _ in 0..n {
        e.step().expect("step");
        out.push(e.state());
    }
    out
}

#[test]
fn explore() {
    let s = EngineSettings::default();
    let init = InitialState {
        speed: 5.0,
        roll_rate: 0.05,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let h = run(init, s, 3.0, SteerInput::Free);
    eprintln!("3 s in {:?}", t0.elapsed());
    for st in h.iter().step_by(250) {
        eprintln!("t {:.3} roll {:+.5} steer {:+.5} speed {:.5} yaw {:+.4} pitch {:+.2e} E {:.6} N {:.2}/{:.2} slip {:+.2e} {:+.2e} cerr {:.1e} rc {:?}",
            st.time, st.roll, st.steer, st.speed, st.yaw, st.pitch, st.energy, st.rear_normal_force, st.front_normal_force, st.rear_slip[0], st.front_slip[0], st.constraint_error, st.rear_contact);
    }
}
