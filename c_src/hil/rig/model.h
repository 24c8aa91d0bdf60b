/* model.h - the rig firmware's state over AVSAPlant's variables (rig_model.c):
 * the encoders' homing offsets, set at initialization. */
#ifndef MODEL_H
#define MODEL_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    int32_t link_home, motor_home[2]; /* counts at theta0's rest pose */
    bool warned[2];                   /* an input beyond V_limit, reported once */
} ModelState;

#endif
