/* A flight stack's view of hexafly: the G-controller flying a simple
 * vertical-dynamics plant written in C (m h'' = T - m g - c h'|h'|, with a
 * first-order thrust lag), tracking a 1 m step. Build:
 *   cc -I crates/ffi/include crates/ffi/examples/closed_loop.c \
 *      target/release/libhexafly_ffi.a -lpthread -ldl -lm -o closed_loop
 */
#include <math.h>
#include <stdio.h>
#include "hexafly.h"

int main(void) {
    const double m = 3.0, g = 9.81, t_max = 61.5, tau = 0.05, drag = 0.05;
    const double dt_ctrl = 0.01, dt_plant = 0.001;
    HexaflyGcParams params;
    hexafly_gc_default_params(&params);
    params.u_ff = m * g / t_max; /* hover feed-forward */
    params.precision = 1;        /* float arithmetic, as on a Cortex-M4F */
    HexaflyGc *gc = NULL;
    if (hexafly_gc_new(&params, &gc) != HEXAFLY_STATUS_OK) {
        char msg[256];
        hexafly_last_error(msg, sizeof msg);
        fprintf(stderr, "hexafly_gc_new: %s\n", msg);
        return 1;
    }
    double h = 0.0, v = 0.0, thrust = m * g, u = params.u_ff, worst_late = 0.0;
    HexaflyTelemetry tel;
    for (int k = 0; k < 2000; ++k) {
        const double t = k * dt_ctrl, h_ref = 1.0;
        /* every 100th sample is lost, as a flaky barometer would */
        const double h_meas = (k % 100 == 99) ? NAN : h;
        HexaflyStatus s = hexafly_gc_step(gc, h_ref, 0.0, h_meas, v, dt_ctrl, &u, &tel);
        if (s != HEXAFLY_STATUS_OK && s != HEXAFLY_STATUS_MISSING_SAMPLE) {
            fprintf(stderr, "step failed: %d\n", (int)s);
            return 1;
        }
        for (int j = 0; j < 10; ++j) {
            thrust += (u * t_max - thrust) * dt_plant / tau;
            const double a = (thrust - m * g - drag * v * fabs(v)) / m;
            v += a * dt_plant;
            h += v * dt_plant;
        }
        if (t > 10.0 && fabs(h_ref - h) > worst_late) worst_late = fabs(h_ref - h);
    }
    size_t need = 0;
    hexafly_gc_snapshot(gc, NULL, 0, &need);
    printf("final altitude %.4f m, worst |e| after 10 s %.4f m, %u rules, snapshot %zu bytes\n", h, worst_late,
           tel.rules, need);
    hexafly_gc_free(gc);
    if (worst_late > 0.05) {
        printf("did not track the step\n");
        return 1;
    }
    printf("tracked the step\n");
    return 0;
}
