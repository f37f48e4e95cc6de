//! The paper's simulation (Sec. IV): rejection of the vibration by the feedforward, with the
//! vibration reaching the plant continuously as in the paper's Simulink model.

use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::{rejection_table, PaperScenario, Vibration};

#[test]
fn feedforward_rejects_the_vibration() {
    let base = PaperScenario::default();
    assert_eq!(base.vibration, Vibration::Continuous);
    let modes = [FeedforwardMode::Reduced, FeedforwardMode::Proper, FeedforwardMode::Predictive];
    let table = rejection_table(&base, &modes).unwrap();
    for r in &table {
        println!(
            "ff_mode {}: RMS rate error {:.3e} rad/s, attenuation {:.1} dB",
            r.ff_mode.code(),
            r.rms,
            r.attenuation_db
        );
    }
    let db = |m: FeedforwardMode| table.iter().find(|r| r.ff_mode == m).unwrap().attenuation_db;
    assert!(table[0].rms > 1e-3, "without feedforward the vibration must show: {}", table[0].rms);
    assert!(db(FeedforwardMode::Reduced) >= 15.0, "mode 1: {} dB", db(FeedforwardMode::Reduced));
    assert!(db(FeedforwardMode::Predictive) >= 30.0, "mode 3: {} dB", db(FeedforwardMode::Predictive));
    assert!(db(FeedforwardMode::Proper) >= db(FeedforwardMode::Reduced) - 0.5);
}

#[test]
fn holding_the_vibration_flatters_the_reduced_feedforward() {
    // With a_B held over each controller period the sample sees exactly what the plant sees;
    // mode 1 then looks much better than against the continuous vibration.
    let modes = [FeedforwardMode::Reduced];
    let cont = rejection_table(&PaperScenario::default(), &modes).unwrap()[1].attenuation_db;
    let held = PaperScenario { vibration: Vibration::Held, output_step: 0.005, ..Default::default() };
    let held = rejection_table(&held, &modes).unwrap()[1].attenuation_db;
    println!("mode 1: {cont:.1} dB against the continuous vibration, {held:.1} dB when held per sample");
    assert!(held > cont + 10.0);
}

#[test]
fn errors_in_the_identified_unbalance_and_a_computation_delay_cost_rejection() {
    let modes = [FeedforwardMode::Reduced, FeedforwardMode::Predictive];
    let exact = rejection_table(&PaperScenario::default(), &modes).unwrap();
    let wrong = PaperScenario { ff_coefficient_error: 0.3, ..Default::default() };
    let wrong = rejection_table(&wrong, &modes).unwrap();
    // A 30 % error in A, B leaves 30 % of the disturbance: at most about 10.5 dB.
    for r in &wrong[1..] {
        println!("30 % error, ff_mode {}: {:.1} dB", r.ff_mode.code(), r.attenuation_db);
        assert!(r.attenuation_db < 11.0 && r.attenuation_db > 9.0);
    }
    let delayed = PaperScenario { computation_delay: true, ..Default::default() };
    let delayed = rejection_table(&delayed, &modes).unwrap();
    println!(
        "one-sample delay: mode 1 {:.1} dB (vs {:.1}), mode 3 {:.1} dB (vs {:.1})",
        delayed[1].attenuation_db, exact[1].attenuation_db, delayed[2].attenuation_db, exact[2].attenuation_db
    );
    assert!(delayed[1].attenuation_db < exact[1].attenuation_db);
    // The predictive mode accounts for the delay in its horizon.
    assert!(delayed[2].attenuation_db >= 25.0);
}
