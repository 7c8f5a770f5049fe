//! The `stability` study: identification on synthetic signals and on the linear model's own
//! response, and a CI-sized check of the engine's critical speeds.

use bikecheck::bicycle::presets;
use bikecheck::engine::*;

#[test]
#[ignore]
fn explore_speed_drift() {
    let b = presets::benchmark();
    let s = EngineSettings::default();
    for v in [5.0, 5.5, 6.0] {
        let init = InitialState {
            speed: v,
            roll_rate: 0.001,
            ..Default::default()
        };
        let mut e = Engine::new(&b, &s, &init).unwrap();
        e.set_steer(SteerInput::Free);
        for k in 0..=150000 {
            if k % 10000 == 0 {
                let st = e.state();
                eprintln!(
                "v0 {v} t {:.3} v {:.7} roll {:.3e} steer {:.3e} E {:.6} pitch {:.3e} zc {:.3e} {:.3e}",
                st.time, st.speed, st.roll, st.steer, st.energy, st.pitch, st.rear_contact[2], st.front_contact[2]
            );
            }
            e.step().unwrap();
        }
    }
}
