//! Live-actor tests on a toy plant (a first-order lag following a square
//! reference) under a `ManualClock`: the tests step time, so nothing here
//! depends on how fast the machine is (issue #16). Pacing, decimation,
//! parameter changes, the log-before-broadcast order, gaps, idle stop, slot
//! reclaiming and the drop guard.

use std::sync::Arc;
use std::sync::mpsc as std_mpsc;
use std::time::Duration;

use serde_json::{Value, json};
use sim_core::control::ControllerConfig;
use sim_core::{Sample, ScenarioError};
use tokio::sync::broadcast::error::TryRecvError;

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
    fn step(&mut self) -> Result<Sample, LivePlantError> {
        self.steps += 1;
        self.t = self.steps as f64 * 0.001;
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
    fn set_controller(&mut self, c: &ControllerConfig) -> Result<(), LivePlantError> {
        match c {
            ControllerConfig::PiAgc { kp, .. } => {
                self.k = *kp;
                Ok(())
            }
            _ => Err(ScenarioError::new("controller.kind", "toy plant takes pi_agc only").into()),
        }
    }
    fn take_cycle_metrics(&mut self) -> Option<Metrics> {
        self.steps
            .is_multiple_of(1000)
            .then(|| toy_metrics(self.steps as usize))
    }
}

/// A cycle's metrics: only its sample count is the toy's.
fn toy_metrics(samples: usize) -> Metrics {
    let program = sim_core::reference::ReferenceProgram::preset("tc1").expect("preset");
    let none = sim_core::metrics::MetricsAccumulator::new(&program, 0.0, 0.001).finish();
    Metrics { samples, ..none }
}

/// 50 frames per second of the manual clock.
const TICK: Duration = Duration::from_millis(20);

fn cfg(speed: f64, idle: Duration) -> RunnerConfig {
    RunnerConfig {
        session_id: "t".into(),
        param_set: 1,
        speed,
        sample_rate_hz: 100,
        frame_rate_hz: 50,
        idle_timeout: idle,
        controller: kp(5.0),
    }
}

fn registry(max_live: usize, buffer: usize) -> (LiveRegistry, Arc<ManualClock>) {
    let clock = Arc::new(ManualClock::default());
    let reg = LiveRegistry::new(max_live, buffer).with_clock(clock.clone());
    (reg, clock)
}

fn toy() -> PlantFactory {
    Box::new(|| {
        Ok(Box::new(Toy {
            t: 0.0,
            x: 0.0,
            k: 5.0,
            steps: 0,
        }) as Box<dyn LivePlant>)
    })
}

type Seen = Arc<Mutex<Vec<(u64, i64)>>>;

/// Attach a viewer to session `id`, starting its toy run.
fn start_as(reg: &LiveRegistry, id: &str, c: RunnerConfig) -> Result<(Attached, Seen), StartError> {
    let cycles = Arc::new(Mutex::new(Vec::new()));
    let seen = cycles.clone();
    let on_cycle: OnCycle =
        Box::new(move |c: u64, p: i64, _m: Metrics| seen.lock().unwrap().push((c, p)));
    reg.attach(id, 16, move || (c, toy(), on_cycle))
        .map(|a| (a, cycles))
}

fn start(reg: &LiveRegistry, c: RunnerConfig) -> (Attached, Seen) {
    start_as(reg, "t", c).unwrap()
}

fn parse(m: &Telemetry) -> Value {
    serde_json::from_str(&m.text).unwrap()
}

/// The next message, stepping the clock one frame period when none is
/// queued (every period of a running toy produces a frame; the runner's
/// first status may come before the test subscribes). Time moves only
/// while the runner sleeps, so it never sees two periods at once: an empty
/// queue while it is awake means it is still publishing the present.
async fn next_msg(
    rx: &mut broadcast::Receiver<Arc<Telemetry>>,
    clock: &ManualClock,
) -> Arc<Telemetry> {
    let patience = Duration::from_secs(30);
    let deadline = tokio::time::Instant::now() + patience;
    loop {
        match rx.try_recv() {
            Ok(m) => return m,
            Err(TryRecvError::Empty) => {}
            Err(e) => panic!("{e:?}"),
        }
        if clock.advance_if_asleep(TICK) {
            return tokio::time::timeout(patience, rx.recv())
                .await
                .expect("a frame period produces a message")
                .expect("stream open");
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the runner neither published nor went to sleep"
        );
        // Real time, only to let the runner's thread get on.
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
}

async fn next(rx: &mut broadcast::Receiver<Arc<Telemetry>>, clock: &ManualClock) -> Value {
    parse(&*next_msg(rx, clock).await)
}

/// Step until the run's final status.
async fn until_end(
    rx: &mut broadcast::Receiver<Arc<Telemetry>>,
    clock: &ManualClock,
) -> Arc<Telemetry> {
    loop {
        let m = next_msg(rx, clock).await;
        if m.end.is_some() {
            return m;
        }
    }
}

async fn next_of_type(
    rx: &mut broadcast::Receiver<Arc<Telemetry>>,
    clock: &ManualClock,
    ty: &str,
) -> Value {
    loop {
        let v = next(rx, clock).await;
        if v["type"] == ty {
            return v;
        }
    }
}

/// The clock moves only for a thread that waits for a later time.
#[test]
fn a_manual_clock_moves_only_while_someone_sleeps() {
    let clock = Arc::new(ManualClock::default());
    assert!(!clock.advance_if_asleep(TICK), "nobody asleep");
    let sleeper = {
        let clock = clock.clone();
        std::thread::spawn(move || clock.sleep_until(TICK))
    };
    while !clock.advance_if_asleep(TICK) {
        std::thread::yield_now();
    }
    sleeper.join().unwrap();
    assert_eq!(clock.now(), TICK);
    assert!(
        !clock.advance_if_asleep(TICK),
        "the sleeper has woken and left"
    );
    assert_eq!(clock.now(), TICK);
}

fn kp(kp: f64) -> ControllerConfig {
    ControllerConfig::PiAgc {
        kp,
        ki: 0.0,
        integral_window_m: 0.0,
        compensator: Default::default(),
        adaptation: None,
    }
}

/// Issue #16's flaky test, now on a stepped clock that moves only while the
/// runner sleeps (it used to fail 7/20 with the cores busy on the wall
/// clock, and still now and then on a clock moved while the runner was
/// publishing: a frame of two periods).
#[tokio::test]
async fn frames_are_decimated_and_tagged_and_changes_apply() {
    let (reg, clock) = registry(2, 256);
    let (live, cycles) = start(&reg, cfg(20.0, Duration::from_secs(30)));
    let mut rx = live.handle.subscribe();
    let f = next_of_type(&mut rx, &clock, "frame").await;
    assert_eq!(f["param_set"], 1);
    // One 20 ms frame period × speed 20 = 0.4 s of a 1 kHz plant, sampled at
    // 100 Hz: 40 samples 10 ms apart.
    let t = f["samples"]["t_s"].as_array().unwrap();
    // (39 when the float debt of 0.4 s falls just short of the 400th step.)
    assert!((39..=40).contains(&t.len()), "{f}");
    let dt = t[1].as_f64().unwrap() - t[0].as_f64().unwrap();
    assert!((dt - 0.01).abs() < 1e-9, "dt {dt}");
    assert!(live.handle.send(Command::SetController {
        param_set: 7,
        config: kp(40.0),
    }));
    let c = next_of_type(&mut rx, &clock, "controller").await;
    assert_eq!(c["param_set"], 7);
    // The controller in force, every field (SPEC §7 table) as viewers read it.
    let sent = json!({"kind": "pi_agc", "kp": 40.0, "ki": 0.0, "integral_window_m": 0.0, "compensator": "agc"});
    assert_eq!(c["controller"], sent);
    assert_eq!(live.handle.controller(), kp(40.0), "a new viewer's hello");
    // Every later frame carries set 7 and its samples show the new gain (u = k).
    let f = next_of_type(&mut rx, &clock, "frame").await;
    assert_eq!(f["param_set"], 7);
    assert!(
        f["samples"]["u"]
            .as_array()
            .unwrap()
            .iter()
            .all(|u| u.as_f64() == Some(40.0))
    );
    // The cycle of the change is mixed and not logged; the next one is, and
    // it is in the log by the time its `cycle` message is seen.
    let logged = loop {
        let c = next_of_type(&mut rx, &clock, "cycle").await;
        if c["mixed"] == false {
            break c;
        }
    };
    let n = logged["cycle"].as_u64().unwrap();
    assert!(cycles.lock().unwrap().contains(&(n, 7)), "{logged}");
    reg.stop_all(StopReason::ShuttingDown);
}

/// The order itself: `on_cycle` (the log) runs before viewers hear of the
/// cycle. The log call blocks until the test has looked at the broadcast.
#[tokio::test]
async fn a_cycle_is_logged_before_it_is_broadcast() {
    let (reg, clock) = registry(1, 4096);
    let (logged_tx, mut logged) = tokio::sync::mpsc::unbounded_channel::<u64>();
    let (ack, acked) = std_mpsc::channel::<()>();
    let on_cycle: OnCycle = Box::new(move |c: u64, _p: i64, _m: Metrics| {
        let _ = logged_tx.send(c);
        let _ = acked.recv();
    });
    let live = reg
        .attach("t", 16, || {
            (cfg(20.0, Duration::from_secs(30)), toy(), on_cycle)
        })
        .unwrap();
    let mut rx = live.handle.subscribe();
    let mut spy = live.handle.subscribe();
    // Step time (a frame per period) until the runner is inside the log call.
    let cycle = loop {
        clock.advance(TICK);
        tokio::select! {
            c = logged.recv() => break c.unwrap(),
            _ = spy.recv() => {}
        }
    };
    let mut early = Vec::new();
    while let Ok(m) = rx.try_recv() {
        let v = parse(&m);
        if v["type"] == "cycle" {
            early.push(v);
        }
    }
    ack.send(()).unwrap();
    assert!(
        early.is_empty(),
        "cycle {cycle} reached viewers before the log: {early:?}"
    );
    assert_eq!(next_of_type(&mut rx, &clock, "cycle").await["cycle"], cycle);
    drop(ack);
    reg.stop_all(StopReason::ShuttingDown);
    clock.advance(TICK);
}

/// Issue #11: the cycle in which the parameters change ran under two sets;
/// it is flagged `mixed` and not logged, so "tried so far" and the wizard
/// count only cycles run entirely with one set.
#[tokio::test]
async fn a_cycle_with_a_parameter_change_counts_for_no_set() {
    let (reg, clock) = registry(2, 4096);
    let (live, cycles) = start(&reg, cfg(5.0, Duration::from_secs(30)));
    let mut rx = live.handle.subscribe();
    // Change early in a cycle (toy cycles are 1 s of simulated time).
    loop {
        let f = next_of_type(&mut rx, &clock, "frame").await;
        let t = f["samples"]["t_s"].as_array().unwrap();
        if t.last()
            .and_then(Value::as_f64)
            .is_some_and(|t| t % 1.0 < 0.5)
        {
            break;
        }
    }
    live.handle.send(Command::SetController {
        param_set: 7,
        config: kp(40.0),
    });
    next_of_type(&mut rx, &clock, "controller").await;
    let first = next_of_type(&mut rx, &clock, "cycle").await;
    assert_eq!(
        (first["param_set"].as_i64(), first["mixed"].as_bool()),
        (Some(7), Some(true)),
        "{first}"
    );
    let second = next_of_type(&mut rx, &clock, "cycle").await;
    assert_eq!(second["mixed"].as_bool(), Some(false), "{second}");
    let logged = cycles.lock().unwrap().clone();
    let n = |m: &Value| m["cycle"].as_u64().unwrap();
    assert!(
        !logged.contains(&(n(&first), 7)),
        "mixed cycle logged: {logged:?}"
    );
    assert!(logged.contains(&(n(&second), 7)), "{logged:?}");
    reg.stop_all(StopReason::ShuttingDown);
    clock.advance(TICK);
}

#[tokio::test]
async fn a_lagging_receiver_gets_lagged_and_memory_stays_bounded() {
    let (reg, clock) = registry(1, 4);
    let (live, _) = start(&reg, cfg(50.0, Duration::from_secs(30)));
    let mut rx = live.handle.subscribe();
    // Far more than 4 messages: 50 frame periods, about one a period.
    let mut spy = live.handle.subscribe();
    for _ in 0..50 {
        clock.advance(TICK);
        let _ = spy.recv().await;
    }
    match rx.try_recv() {
        Err(TryRecvError::Lagged(n)) => assert!(n > 0),
        other => panic!("expected Lagged, got {other:?}"),
    }
    assert!(rx.len() <= 4, "the buffer is bounded");
    reg.stop_all(StopReason::ShuttingDown);
    clock.advance(TICK);
}

#[tokio::test]
async fn stops_when_idle_and_registry_forgets_it() {
    let (reg, clock) = registry(1, 16);
    let (live, _) = start(&reg, cfg(1.0, Duration::from_millis(50)));
    let mut rx = live.handle.subscribe();
    let mut st = live.handle.status_watch();
    drop(live.guard);
    while st.borrow().end.is_none() {
        next(&mut rx, &clock).await;
    }
    assert_eq!(
        st.borrow_and_update().end,
        Some(RunEnd::Stopped(StopReason::IdleTimeout))
    );
    assert!(reg.get("t").is_none());
    assert_eq!(reg.running(), 0);
}

#[tokio::test]
async fn the_final_status_names_the_reason() {
    let (reg, clock) = registry(1, 64);
    let (live, _) = start(&reg, cfg(1.0, Duration::from_secs(5)));
    let mut rx = live.handle.subscribe();
    reg.stop("t", StopReason::SessionDeleted);
    let last = until_end(&mut rx, &clock).await;
    assert_eq!(last.end, Some(RunEnd::Stopped(StopReason::SessionDeleted)));
    let v = parse(&last);
    assert_eq!(
        (v["state"].as_str(), v["reason"].as_str()),
        (Some("stopped"), Some("session_deleted"))
    );
    assert_eq!(v["message"], "session deleted");
}

#[tokio::test]
async fn a_rejected_controller_fails_the_run_with_a_typed_error() {
    let (reg, clock) = registry(1, 64);
    let (live, _) = start(&reg, cfg(1.0, Duration::from_secs(5)));
    let mut rx = live.handle.subscribe();
    live.handle.send(Command::SetController {
        param_set: 2,
        config: ControllerConfig::OpenLoop { command: vec![] },
    });
    let last = until_end(&mut rx, &clock).await;
    match &last.end {
        Some(RunEnd::Failed(LivePlantError::Controller(e))) => {
            assert_eq!(e.field, "controller.kind")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(parse(&last)["reason"], "controller_rejected");
}

#[tokio::test]
async fn limit_on_live_simulations_while_each_has_a_viewer() {
    let (reg, clock) = registry(1, 16);
    let (_live, _) = start(&reg, cfg(1.0, Duration::from_secs(5)));
    let r = reg.attach("other", 16, || {
        unreachable!("must not build a second plant")
    });
    assert_eq!(r.err(), Some(StartError::Full(1)));
    reg.stop_all(StopReason::ShuttingDown);
    clock.advance(TICK);
}

/// Issue #17 item 9: the slot of a run is free as soon as its last viewer
/// leaves (it used to be held for the whole idle timeout, 60 s by default,
/// while the 429 said `Retry-After: 1`).
#[tokio::test]
async fn the_last_viewer_leaving_frees_the_slot() {
    let (reg, clock) = registry(1, 16);
    let (a, _) = start_as(&reg, "a", cfg(1.0, Duration::from_secs(3600))).unwrap();
    let mut a_status = a.handle.status_watch();
    drop(a.guard);
    let (b, _) = start_as(&reg, "b", cfg(1.0, Duration::from_secs(3600))).expect("slot reclaimed");
    clock.advance(TICK);
    let ended = a_status
        .wait_for(|s| s.end.is_some())
        .await
        .unwrap()
        .end
        .clone();
    assert_eq!(ended, Some(RunEnd::Stopped(StopReason::SlotReclaimed)));
    assert_eq!(reg.running(), 1);
    // b has its viewer: a third session finds no slot.
    assert_eq!(
        start_as(&reg, "c", cfg(1.0, Duration::from_secs(1))).err(),
        Some(StartError::Full(1))
    );
    drop(b);
    reg.stop_all(StopReason::ShuttingDown);
    clock.advance(TICK);
}

#[tokio::test]
async fn viewers_per_run_are_bounded_and_nothing_starts_after_stop_all() {
    let (reg, clock) = registry(2, 16);
    let (first, _) = start(&reg, cfg(1.0, Duration::from_secs(5)));
    let more: Vec<_> = (1..16)
        .map(|_| reg.attach_running("t", 16).unwrap().unwrap())
        .collect();
    assert_eq!(first.handle.viewers(), 16);
    assert_eq!(
        reg.attach_running("t", 16).unwrap().err(),
        Some(StartError::TooManyViewers(16))
    );
    drop(more);
    assert!(reg.attach_running("t", 16).unwrap().is_ok());
    reg.stop_all(StopReason::ShuttingDown);
    assert_eq!(
        start_as(&reg, "u", cfg(1.0, Duration::from_secs(5))).err(),
        Some(StartError::ShuttingDown)
    );
    clock.advance(TICK);
}

/// The drop guard (STYLE 4): when the registry goes away its runs end, even
/// while a viewer still holds a handle.
#[tokio::test]
async fn dropping_the_registry_ends_its_runs() {
    let (reg, clock) = registry(1, 16);
    let (live, _) = start(&reg, cfg(1.0, Duration::from_secs(3600)));
    let mut st = live.handle.status_watch();
    drop(reg);
    clock.advance(TICK);
    let end = st.wait_for(|s| s.end.is_some()).await.unwrap().end.clone();
    assert_eq!(end, Some(RunEnd::Stopped(StopReason::OwnerGone)));
}

/// The tuning assist's TC1 M-STA, with or without the adaptive AGC.
fn tc1_msta(adaptive: bool) -> ControllerConfig {
    ControllerConfig::Msta {
        gamma_bar: 6.35,
        delta: 4.6,
        integral_window_m: 2.45e-4,
        error_unit_m: 1e-3,
        compensator: Default::default(),
        adaptation: adaptive.then(Default::default),
    }
}

/// ρ̂ per direction of the frames until `cycles` more cycles completed.
async fn rho_until_cycles(
    rx: &mut broadcast::Receiver<Arc<Telemetry>>,
    clock: &ManualClock,
    cycles: usize,
) -> (Vec<bool>, Vec<[f64; 2]>) {
    let (mut flags, mut rho, mut seen) = (Vec::new(), Vec::new(), 0);
    while seen < cycles {
        let m = next(rx, clock).await;
        match m["type"].as_str() {
            Some("cycle") => seen += 1,
            Some("frame") => {
                let s = &m["samples"];
                let col = |k: &str| s[k].as_array().expect(k).clone();
                let (ext, ret) = (col("rho_extend"), col("rho_retract"));
                assert_eq!(ext.len(), col("t_s").len(), "one ρ̂ per sample");
                assert_eq!(ret.len(), ext.len());
                flags.push(m["adaptation"].as_bool().expect("adaptation flag"));
                rho.extend(
                    ext.iter()
                        .zip(&ret)
                        .map(|(a, b)| [a.as_f64().unwrap(), b.as_f64().unwrap()]),
                );
            }
            _ => {}
        }
    }
    (flags, rho)
}

/// Issue #15: live frames carry ρ̂ per direction. On axis 2 / TC1 with a
/// true K_vA 15 % below the data sheet the adaptive AGC's ρ̂ moves towards
/// 0.85 in both directions; switched off live it is 1 in every sample, and
/// switched on again it learns again from 1.
#[tokio::test]
async fn live_frames_carry_rho_which_learns_a_valve_gain_error_only_when_on() {
    use sim_core::control::DriveModel;
    use sim_core::control::seed_tables::{TestCase, seed_scenario};
    let (reg, clock) = registry(2, 4096);
    let mut s = seed_scenario(TestCase::Tc1, &tc1_msta(true)).expect("preset");
    let drive = DriveModel::from_plant(&s.plant);
    s.plant.valve.k_va *= 0.85;
    let mut c = cfg(100.0, Duration::from_secs(600));
    c.controller = tc1_msta(true);
    let factory: PlantFactory = Box::new(move || {
        crate::engine::SimPlant::with_drive(&s, drive).map(|p| Box::new(p) as Box<dyn LivePlant>)
    });
    let on_cycle: OnCycle = Box::new(|_, _, _| {});
    let live = reg
        .attach("rho", 16, move || (c, factory, on_cycle))
        .unwrap();
    let mut rx = live.handle.subscribe();
    let (flags, rho) = rho_until_cycles(&mut rx, &clock, 2).await;
    assert!(flags.iter().all(|&a| a), "adaptation in force");
    let last = rho.last().copied().expect("samples");
    for (d, r) in ["extend", "retract"].iter().zip(last) {
        assert!((r - 0.85).abs() < 0.05, "ρ̂ {d} {r} after two passes");
    }
    assert!(live.handle.send(Command::SetController {
        param_set: 2,
        config: tc1_msta(false),
    }));
    next_of_type(&mut rx, &clock, "controller").await;
    let (flags, rho) = rho_until_cycles(&mut rx, &clock, 1).await;
    assert!(flags.iter().all(|&a| !a), "switched off");
    assert!(
        !rho.is_empty() && rho.iter().all(|r| *r == [1.0, 1.0]),
        "no correction while off"
    );
    assert!(live.handle.send(Command::SetController {
        param_set: 3,
        config: tc1_msta(true),
    }));
    next_of_type(&mut rx, &clock, "controller").await;
    // The pass of the change is partial: one whole pass after it.
    let (flags, rho) = rho_until_cycles(&mut rx, &clock, 2).await;
    assert!(flags.iter().all(|&a| a), "switched on again");
    assert!(
        (rho[0][0] - 1.0).abs() < 1e-3,
        "starts from the data sheet: {:?}",
        rho[0]
    );
    let last = rho.last().copied().unwrap();
    assert!(last.iter().all(|r| *r < 0.95), "learns again: {last:?}");
    reg.stop_all(StopReason::ShuttingDown);
}
