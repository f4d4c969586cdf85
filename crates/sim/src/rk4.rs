//! Fixed-step classic fourth-order Runge–Kutta.

/// A state that RK4 can combine: `self + h · d`.
pub trait OdeState: Copy {
    /// `self + h · d`, where `d` is a time derivative of the same shape.
    fn axpy(&self, h: f64, d: &Self) -> Self;
}

/// One classic RK4 step of `ẋ = f(t, x)` from `(t, x)` over `dt`.
#[inline]
pub fn rk4_step<S: OdeState, F: FnMut(f64, &S) -> S>(mut f: F, t: f64, x: &S, dt: f64) -> S {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * dt, &x.axpy(0.5 * dt, &k1));
    let k3 = f(t + 0.5 * dt, &x.axpy(0.5 * dt, &k2));
    let k4 = f(t + dt, &x.axpy(dt, &k3));
    // x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
    x.axpy(dt / 6.0, &k1).axpy(dt / 3.0, &k2).axpy(dt / 3.0, &k3).axpy(dt / 6.0, &k4)
}

impl OdeState for f64 {
    fn axpy(&self, h: f64, d: &Self) -> Self {
        self + h * d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order_on_exponential() {
        let err = |dt: f64| {
            let mut x = 1.0;
            let n = (1.0 / dt).round() as usize;
            for i in 0..n {
                x = rk4_step(|t, x: &f64| -x + t.sin(), i as f64 * dt, &x, dt);
            }
            // exact: x(t) = (3/2) e^{-t} + (sin t − cos t)/2
            let exact = 1.5 * (-1.0f64).exp() + (1.0f64.sin() - 1.0f64.cos()) / 2.0;
            (x - exact).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
