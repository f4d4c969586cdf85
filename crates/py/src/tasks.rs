//! The altitude task for reinforcement learning: `hexafly.gym`'s cores.

use hexafly_lab::experiment::scenario::{Scenario, ScenarioEnv};
use hexafly_lab::flight::{Sensed, Stepper, TrackingReward};

/// Cap on one sample's cost in the integral reward, m² (an error of 10 m).
pub(crate) const REWARD_CAP: f64 = 100.0;

/// The reward `hexafly.gym` names `form` for scenario `scn`.
fn reward_of(scn: &Scenario, form: &str) -> PyResult<TrackingReward> {
    match form {
        "integral" => Ok(TrackingReward::integral(REWARD_CAP, scn.config.duration, scn.config.control_dt)),
        "sample" => Ok(TrackingReward { dt: scn.config.control_dt, ..TrackingReward::default() }),
        other => Err(value_error(format!("reward should be one of integral, sample, but is {other:?}"))),
    }
}
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::flights::scenario_from;
use crate::value_error;

/// Bound of every observation (m, m/s), `hexafly.gym.OBS_LIMIT`.
pub(crate) const OBS_LIMIT: f64 = 1e4;

/// The altitude task of a scenario, for reinforcement learning: the agent
/// commands the collective; reference, disturbances, faults and sensors come
/// from the scenario. The flight loop is the lab's [`Stepper`], scored by
/// its [`TrackingReward`] (by default `−dt min(e² + 0.1 Δu², 100)` per
/// sample, and the cap until the end on a crash).
pub(crate) struct Task {
    st: Stepper<ScenarioEnv, TrackingReward>,
    sensed: Sensed,
    reward: TrackingReward,
}

impl Task {
    fn new(scn: &Scenario, seed: Option<u64>, reward: TrackingReward) -> PyResult<Self> {
        let mut scn = scn.clone();
        if let Some(s) = seed {
            scn.wind_seed = s;
            scn.sensors.seed = s.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1);
        }
        let env = scn.environment();
        let mut st = Stepper::new(&scn.flown, &scn.config, scn.reference, env, reward).map_err(value_error)?;
        let sensed = st.sense();
        Ok(Self { st, sensed, reward })
    }

    fn time(&self) -> f64 {
        self.st.time()
    }

    /// `[e, ė, h, ḣ, h_d, ḣ_d]` from the measurement (NaN where missing),
    /// each within ±[`OBS_LIMIT`] (the Gymnasium Box; NaN stays NaN).
    fn observe(&self, out: &mut [f64]) {
        let x = &self.sensed;
        let (r, rd) = (x.h_ref, x.h_ref_rate);
        let (h, hd) = (x.measurement.h, x.measurement.h_dot);
        let obs = [r - h, rd - hd, h, hd, r, rd].map(|v| v.clamp(-OBS_LIMIT, OBS_LIMIT));
        out.copy_from_slice(&obs);
    }

    /// One control sample with collective `u` (clamped to [0, 1]; a
    /// non-finite one holds the last): (reward, terminated, truncated).
    fn step(&mut self, u: f64) -> (f64, bool, bool) {
        let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { f64::NAN };
        let out = match self.st.step(u) {
            Ok(s) => (s.reward, s.terminated(), s.truncated),
            // A refused input ends the episode as a crash would.
            Err(_) => (self.reward.ended_early(self.st.time()), true, false),
        };
        self.sensed = self.st.sense();
        out
    }
}

/// One altitude task (the core of `hexafly.gym.AltitudeEnv`).
#[pyclass(module = "hexafly._hexafly")]
pub(crate) struct TaskCore {
    base: Scenario,
    task: Task,
    obs: [f64; 6],
    reward: TrackingReward,
}

#[pymethods]
impl TaskCore {
    #[new]
    #[pyo3(signature = (text, path, reward="integral"))]
    fn new(text: &str, path: &str, reward: &str) -> PyResult<Self> {
        let base = scenario_from(text, path)?;
        let reward = reward_of(&base, reward)?;
        let task = Task::new(&base, None, reward)?;
        let mut t = Self { base, task, obs: [0.0; 6], reward };
        t.task.observe(&mut t.obs);
        Ok(t)
    }

    /// Start again; `seed` reseeds turbulence and sensor noise.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.task = Task::new(&self.base, seed, self.reward)?;
        self.task.observe(&mut self.obs);
        Ok(self.obs.to_vec().into_pyarray(py))
    }

    /// One control sample: (observation, reward, terminated, truncated).
    fn step<'py>(&mut self, py: Python<'py>, u: f64) -> (Bound<'py, PyArray1<f64>>, f64, bool, bool) {
        let (r, term, trunc) = self.task.step(u);
        self.task.observe(&mut self.obs);
        (self.obs.to_vec().into_pyarray(py), r, term, trunc)
    }

    /// The time of the next sample, s.
    #[getter]
    fn t(&self) -> f64 {
        self.task.time()
    }
    /// Control samples in an episode.
    #[getter]
    fn horizon(&self) -> usize {
        self.task.st.horizon()
    }
    /// The control period, s.
    #[getter]
    fn control_dt(&self) -> f64 {
        self.base.config.control_dt
    }
    /// The hover collective of the designed vehicle (what the baselines are told).
    #[getter]
    fn hover_collective(&self) -> f64 {
        self.base.feed_forward()
    }
}

/// Many altitude tasks stepped in one call (the core of
/// `hexafly.gym.AltitudeVectorEnv`), with automatic reset of finished ones.
#[pyclass(module = "hexafly._hexafly")]
pub(crate) struct TaskBatch {
    base: Scenario,
    tasks: Vec<Task>,
    episodes: Vec<u64>,
    seed: u64,
    reward: TrackingReward,
}

#[pymethods]
impl TaskBatch {
    #[new]
    #[pyo3(signature = (text, path, n, reward="integral"))]
    fn new(text: &str, path: &str, n: usize, reward: &str) -> PyResult<Self> {
        if !(1..=100_000).contains(&n) {
            return Err(value_error(format!("num_envs should be in [1, 100000], but is {n}")));
        }
        let base = scenario_from(text, path)?;
        let reward = reward_of(&base, reward)?;
        let tasks = (0..n).map(|i| Task::new(&base, Some(i as u64), reward)).collect::<PyResult<Vec<_>>>()?;
        Ok(Self { base, tasks, episodes: vec![0; n], seed: 0, reward })
    }

    /// Reset every task; task i's noise comes from `seed` and i.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.seed = seed.unwrap_or(self.seed);
        let n = self.tasks.len();
        for i in 0..n {
            let s = self.seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
            self.tasks[i] = Task::new(&self.base, Some(s), self.reward)?;
            self.episodes[i] = 0;
        }
        let mut obs = vec![0.0; 6 * n];
        for (t, o) in self.tasks.iter().zip(obs.chunks_exact_mut(6)) {
            t.observe(o);
        }
        Ok(obs.into_pyarray(py))
    }

    /// Step every task with its collective in `u` (length num_envs):
    /// observations (num_envs × 6, flat), rewards, terminated, truncated
    /// (bool arrays), and the final observations (num_envs × 6, flat; NaN
    /// rows for tasks that go on), or None when no episode ended. A
    /// finished task is reset (new noise) in the same call and its row of
    /// observations is its new episode's first.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Option<Bound<'py, PyArray1<f64>>>,
    )> {
        let n = self.tasks.len();
        let u: Vec<f64> = u.as_array().iter().copied().collect();
        if u.len() != n {
            return Err(value_error(format!("actions should have length {n}, but have {}", u.len())));
        }
        let base = &self.base;
        let seed = self.seed;
        let tasks = &mut self.tasks;
        let episodes = &mut self.episodes;
        let reward = self.reward;
        let (obs, rew, term, trunc, fin) = py.allow_threads(move || {
            use rayon::prelude::*;
            let mut obs = vec![0.0; 6 * n];
            let mut fin = vec![f64::NAN; 6 * n];
            let mut out = vec![(0.0, false, false); n];
            // Tasks are independent: stepped in parallel, the same numbers
            // whatever the thread count.
            tasks
                .par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(obs.par_chunks_mut(6).zip(fin.par_chunks_mut(6)))
                .zip(out.par_iter_mut().zip(u.par_iter()))
                .enumerate()
                .for_each(|(i, (((task, ep), (o, f)), (res, &ui)))| {
                    let (r, a, b) = task.step(ui);
                    *res = (r, a, b);
                    if a || b {
                        task.observe(f);
                        *ep += 1;
                        let s = seed.wrapping_mul(1_000_003).wrapping_add(i as u64).wrapping_add(*ep << 32);
                        if let Ok(t) = Task::new(base, Some(s), reward) {
                            *task = t;
                        }
                    }
                    task.observe(o);
                });
            let rew = out.iter().map(|x| x.0).collect::<Vec<f64>>();
            let term = out.iter().map(|x| x.1).collect::<Vec<bool>>();
            let trunc = out.iter().map(|x| x.2).collect::<Vec<bool>>();
            (obs, rew, term, trunc, fin)
        });
        // The final observations only when an episode ended.
        let fin = (term.iter().zip(&trunc).any(|(a, b)| *a || *b)).then(|| fin.into_pyarray(py));
        Ok((obs.into_pyarray(py), rew.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py), fin))
    }

    /// Number of tasks.
    #[getter]
    fn num_envs(&self) -> usize {
        self.tasks.len()
    }
}
