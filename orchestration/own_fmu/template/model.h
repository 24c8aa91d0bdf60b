/* {NAME}: the controller's internal state. Plain data, no pointers: the FMI glue
 * copies it byte for byte (FMU state snapshots, reset). */
#ifndef MODEL_H
#define MODEL_H

typedef struct {
    double integral; /* integral of the position error (rad.s) */
    double e_prev;   /* the error at the start of the last step (rad) */
    double h_prev;   /* the length of the last step (s); 0 before the first */
} ModelState;

#endif
