#ifndef GLUEPROBE_MODEL_H
#define GLUEPROBE_MODEL_H

#include <stdint.h>

typedef struct {
    double x;
    int32_t steps;
} ModelState;

#endif
