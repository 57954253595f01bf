//! Live-actor tests on a toy plant (a first-order lag following a square
//! reference): pacing, decimation, parameter changes, gaps, idle stop.

use std::sync::Arc;
use std::time::Duration;

use serde_json::{Value, json};
use sim_core::Sample;
use sim_core::control::ControllerConfig;

use super::*;

/// x' = k·(x_ref − x) with k from a `pi_agc` config's `kp`; 1 s cycles.
struct Toy {
    t: f64,
    x: f64,
    k: f64,
    steps: u64,
}

impl LivePlant for Toy {
    fn control_period_s(&self) -> f64 {
        0.001
    }
    fn time_s(&self) -> f64 {
        self.t
    }
    fn step(&mut self) -> Result<Sample, String> {
        self.t += 0.001;
        self.steps += 1;
        let r = if (self.t % 1.0) < 0.5 { 1.0 } else { 0.0 };
        self.x += 0.001 * self.k * (r - self.x);
        Ok(Sample {
            t_s: self.t,
            x_ref_m: r,
            x_m: self.x,
            e_m: self.x - r,
            u: self.k,
            ..Default::default()
        })
    }
    fn set_controller(&mut self, c: &ControllerConfig) -> Result<(), String> {
        match c {
            ControllerConfig::PiAgc { kp, .. } => {
                self.k = *kp;
                Ok(())
            }
            _ => Err("toy plant takes pi_agc only".into()),
        }
    }
    fn take_cycle_metrics(&mut self) -> Option<Value> {
        self.steps
            .is_multiple_of(1000)
            .then(|| json!({ "steps": self.steps }))
    }
}

fn cfg(speed: f64, idle: Duration) -> RunnerConfig {
    RunnerConfig {
        session_id: "t".into(),
        param_set: 1,
        speed,
        sample_rate_hz: 100,
        frame_rate_hz: 50,
        idle_timeout: idle,
        controller: json!({"kind": "pi_agc", "kp": 5.0, "ki": 0.0}),
    }
}

type Seen = Arc<Mutex<Vec<(u64, i64)>>>;

fn start(reg: &LiveRegistry, c: RunnerConfig) -> (LiveHandle, Seen) {
    let cycles = Arc::new(Mutex::new(Vec::new()));
    let seen = cycles.clone();
    let h = reg
        .ensure("t", move || {
            let factory: PlantFactory = Box::new(|| {
                Ok(Box::new(Toy {
                    t: 0.0,
                    x: 0.0,
                    k: 5.0,
                    steps: 0,
                }) as Box<dyn LivePlant>)
            });
            let on_cycle =
                Box::new(move |c: u64, p: i64, _m: Value| seen.lock().unwrap().push((c, p)));
            (
                c,
                factory,
                on_cycle as Box<dyn FnMut(u64, i64, Value) + Send>,
            )
        })
        .unwrap();
    (h, cycles)
}

async fn next_of_type(rx: &mut broadcast::Receiver<Arc<str>>, ty: &str) -> Value {
    loop {
        let m = rx.recv().await.expect("stream open");
        let v: Value = serde_json::from_str(&m).unwrap();
        if v["type"] == ty {
            return v;
        }
    }
}

#[tokio::test]
async fn frames_are_decimated_and_tagged_and_changes_apply() {
    let reg = LiveRegistry::new(2, 256);
    let (h, cycles) = start(&reg, cfg(20.0, Duration::from_secs(30)));
    let _v = h.viewer();
    let mut rx = h.subscribe();
    let f = next_of_type(&mut rx, "frame").await;
    assert_eq!(f["param_set"], 1);
    let t = f["samples"]["t_s"].as_array().unwrap();
    // 100 Hz samples of a 1 kHz plant: consecutive samples 10 ms apart.
    if t.len() >= 2 {
        let dt = t[1].as_f64().unwrap() - t[0].as_f64().unwrap();
        assert!((dt - 0.01).abs() < 1e-9, "dt {dt}");
    }
    let new = ControllerConfig::PiAgc {
        kp: 40.0,
        ki: 0.0,
        integral_window_m: 0.0,
        compensator: Default::default(),
        adaptation: None,
    };
    assert!(h.send(Command::SetController {
        param_set: 7,
        config: new,
        json: json!({"kp": 40})
    }));
    let c = next_of_type(&mut rx, "controller").await;
    assert_eq!(c["param_set"], 7);
    // Every later frame carries set 7 and its samples show the new gain (u = k).
    let f = next_of_type(&mut rx, "frame").await;
    assert_eq!(f["param_set"], 7);
    assert!(
        f["samples"]["u"]
            .as_array()
            .unwrap()
            .iter()
            .all(|u| u.as_f64() == Some(40.0))
    );
    // The cycle of the change is mixed and not logged; the next one is.
    while next_of_type(&mut rx, "cycle").await["mixed"] == true {}
    assert!(!cycles.lock().unwrap().is_empty());
    reg.stop_all("test over");
}

/// Issue #11: the cycle in which the parameters change ran under two sets;
/// it is flagged `mixed` and not logged, so "tried so far" and the wizard
/// count only cycles run entirely with one set.
#[tokio::test]
async fn a_cycle_with_a_parameter_change_counts_for_no_set() {
    let reg = LiveRegistry::new(2, 4096);
    let (h, cycles) = start(&reg, cfg(5.0, Duration::from_secs(30)));
    let _v = h.viewer();
    let mut rx = h.subscribe();
    // Change early in a cycle (toy cycles are 1 s of simulated time).
    loop {
        let f = next_of_type(&mut rx, "frame").await;
        let t = f["samples"]["t_s"].as_array().unwrap();
        if t.last()
            .and_then(Value::as_f64)
            .is_some_and(|t| t % 1.0 < 0.5)
        {
            break;
        }
    }
    let new = ControllerConfig::PiAgc {
        kp: 40.0,
        ki: 0.0,
        integral_window_m: 0.0,
        compensator: Default::default(),
        adaptation: None,
    };
    h.send(Command::SetController {
        param_set: 7,
        config: new,
        json: json!({"kp": 40}),
    });
    next_of_type(&mut rx, "controller").await;
    let first = next_of_type(&mut rx, "cycle").await;
    assert_eq!(
        (first["param_set"].as_i64(), first["mixed"].as_bool()),
        (Some(7), Some(true)),
        "{first}"
    );
    let second = next_of_type(&mut rx, "cycle").await;
    assert_eq!(second["mixed"].as_bool(), Some(false), "{second}");
    let logged = cycles.lock().unwrap().clone();
    let n = |m: &Value| m["cycle"].as_u64().unwrap();
    assert!(
        !logged.contains(&(n(&first), 7)),
        "mixed cycle logged: {logged:?}"
    );
    assert!(logged.contains(&(n(&second), 7)), "{logged:?}");
    reg.stop_all("test over");
}

#[tokio::test]
async fn a_lagging_receiver_gets_lagged_and_memory_stays_bounded() {
    let reg = LiveRegistry::new(1, 4);
    let (h, _) = start(&reg, cfg(50.0, Duration::from_secs(30)));
    let _v = h.viewer();
    let mut rx = h.subscribe();
    // Wait (without sleeping) until far more than 4 messages were produced.
    let mut status = h.status_watch();
    while status.borrow().sim_time_s < 3.0 {
        status.changed().await.unwrap();
    }
    match rx.recv().await {
        Err(broadcast::error::RecvError::Lagged(n)) => assert!(n > 0),
        other => panic!("expected Lagged, got {other:?}"),
    }
    assert!(rx.len() <= 4, "the buffer is bounded");
    reg.stop_all("test over");
}

#[tokio::test]
async fn stops_when_idle_and_registry_forgets_it() {
    let reg = LiveRegistry::new(1, 16);
    let (h, _) = start(&reg, cfg(1.0, Duration::from_millis(50)));
    let mut st = h.status_watch();
    while st.borrow().state != LiveState::Stopped {
        st.changed().await.unwrap();
    }
    assert!(st.borrow().message.as_deref().unwrap().contains("idle"));
    assert!(reg.get("t").is_none());
    assert_eq!(reg.running(), 0);
}

#[tokio::test]
async fn limit_on_live_simulations() {
    let reg = LiveRegistry::new(1, 16);
    let (_h, _) = start(&reg, cfg(1.0, Duration::from_secs(5)));
    let r = reg.ensure("other", || unreachable!("must not build a second plant"));
    assert_eq!(r.err(), Some(StartError::Full(1)));
    reg.stop_all("test over");
}
