#ifndef config_h
#define config_h

// A first-order lag, der(x) = (u - x) / T, y = x: a plant with an input for the
// master's model exchange tests, on the Reference FMUs' framework (their src/).
// storm_at >= 0: from that time on the discrete states never settle (an event storm).

#define MODEL_IDENTIFIER Lag
#define INSTANTIATION_TOKEN "{5b6f3c2e-8f0a-4d2e-9c41-7a1e0b9d2f63}"

#define CO_SIMULATION
#define MODEL_EXCHANGE

#define MAX_CONTINUOUS_STATES 1

#define SET_FLOAT64
#define EVENT_UPDATE

#define FIXED_SOLVER_STEP 0.001
#define DEFAULT_STOP_TIME 2

typedef enum {
    vr_time, vr_x, vr_der_x, vr_u, vr_T, vr_storm_at
} ValueReference;

typedef struct {

    double x;
    double der_x;
    double u;
    double T;
    double storm_at;

} ModelData;

#endif /* config_h */
