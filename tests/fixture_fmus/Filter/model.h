#ifndef FILTER_MODEL_H
#define FILTER_MODEL_H

typedef struct {
    double x;
} ModelState;

#endif
