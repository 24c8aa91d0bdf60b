/* model.h - the rig firmware's state over AVSAPlant's variables (rig_model.c):
 * the encoders' homing offsets, set at initialization. */
#ifndef MODEL_H
#define MODEL_H

#include <stdbool.h>
#include <stdint.h>

/* A step ahead (protocol version 2) moves the motors; undoing it would restore the
 * model's numbers but not the actuator, so this target never steps ahead: the proxy
 * then sends each step as a STEP of its own. */
#define HIL_NO_STEP_AHEAD 1

typedef struct {
    int32_t link_home, motor_home[2]; /* counts at theta0's rest pose */
    bool warned[2];                   /* an input beyond V_limit, reported once */
} ModelState;

#endif
