/*
 * The value cache between a runtime and a slave that offers it (wip-fmu's models, by their
 * _wip_layout): the Real inputs a host sets are held here until the slave needs them, and the
 * Real outputs the slave last gave are handed out from here, so that a communication step costs
 * one Python call per doStep and one per read of outputs after a step or an input changed, instead
 * of one per set and per get. The slave's methods (fmi/base.py) take and give the same values its
 * set_real and get_real would: the results are the same bits.
 *
 * Held inputs are handed to the slave before any other call that reaches it (cache_sync, in the
 * guard of every call but the fast ones), and the held outputs are dropped then, for that call may
 * change them (a parameter, an FMU state, a reset).
 */
#ifndef WIP_FMU_VALUE_CACHE_H
#define WIP_FMU_VALUE_CACHE_H

#include <stddef.h>

typedef struct Instance Instance;
typedef struct _object PyObject;

typedef struct {
    int on;                          /* the slave offers the cache and the instance may use it */
    size_t n_in, n_out;
    size_t n_index;                  /* the index maps' length: the largest value reference + 1 */
    int *in_index, *out_index;       /* by value reference: its place among the inputs / outputs, or -1 */
    double *in_values;
    unsigned char *in_held;          /* which inputs hold a value the slave has not taken */
    int held;                        /* any */
    double *out_values;
    int valid;                       /* out_values are the slave's outputs now */
    PyObject *step, *outputs, *take; /* the slave's _wip_step, _wip_outputs, _wip_take, bound */
} ValueCache;

/* With the GIL, after the slave is made: the cache on when the slave offers it (else off). */
void cache_open(Instance *c);
/* With the GIL: its memory and references released. */
void cache_close(Instance *c);
/* Whether `call` is one the cache serves (the others sync first). */
int cache_serves(const char *call);
/* Held inputs handed to the slave and held outputs dropped: 0 (the failure logged) when the slave refused. */
int cache_sync(Instance *c, const char *fmi_call);
/* A set of Real values: 1 when held here (every reference an input it holds, every value finite). */
int cache_set(Instance *c, const unsigned int vr[], size_t nvr, const double value[], size_t nvalues);
/* A get of Real values: 1 when served from here, with its status in *status. */
int cache_get(Instance *c, const char *fmi_call, const unsigned int vr[], size_t nvr, double value[],
                 size_t nvalues, int *status);
/* With the GIL: the slave's step with the held inputs; the step's status. */
int cache_step(Instance *c, const char *fmi_call, double t, double h);

#endif
