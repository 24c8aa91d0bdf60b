#ifndef GAIN_MODEL_H
#define GAIN_MODEL_H

#include <stdint.h>

typedef struct {
    int32_t steps;
} ModelState;

#endif
