/* The ACC controller as a C library: sensor guard -> integer policy -> safety envelope.
 *
 * Built from firmware-sim/c-lib (Rust, no_std) as libacc_controller.a for thumbv7em-none-eabihf
 * (Cortex-M4F, hard float) or thumbv6m-none-eabi (Cortex-M0). No heap, no global state: the
 * controller lives in storage the caller provides (acc_controller_size() bytes, 8-byte aligned).
 * The policy shape is fixed when the library is built (acc_controller_hidden()); the weights come
 * from a quantised model file (`firmware-sim quantize`) given to acc_controller_init, which copies
 * them into the storage. A library built with ACC_MODEL=file.q8.accp holds that model in flash
 * instead (acc_controller_builtin_model() == 1): the storage keeps only the guard's state, and
 * acc_controller_init takes model = NULL, model_len = 0. The layers run on the target's kernel
 * (SXTB16/SMLAD on Cortex-M4, LDM/MULS on Cortex-M0), bit-exact with the portable one.
 *
 * Semantics: docs/SEMANTICS.md section 8 (sensor guard, quantised policy, safety envelope). A
 * step gives bit for bit what `firmware-sim run` gives on the host for the same readings.
 */
#ifndef ACC_CONTROLLER_H
#define ACC_CONTROLLER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes. */
#define ACC_OK 0
#define ACC_ERR_NULL (-1)    /* a pointer argument is null */
#define ACC_ERR_STORAGE (-2) /* storage too small or not 8-byte aligned */
#define ACC_ERR_MODEL (-3)   /* corrupt model file, not a quantised (integer) one, or one given to a built-in build */
#define ACC_ERR_SHAPE (-4)   /* the model's shape is not the one this library was built for */
#define ACC_ERR_UNINIT (-5)  /* the storage holds no initialised controller */

/* Bits of `valid` in acc_controller_step: which readings the sensors flag valid. */
#define ACC_VALID_EGO 1u
#define ACC_VALID_LEAD 2u
#define ACC_VALID_GAP 4u
#define ACC_VALID_ALL 7u

/* What one step did. */
typedef struct {
    uint8_t held;        /* channels flagged invalid (or NaN/inf) and held */
    uint8_t saturated;   /* channels saturated into range */
    uint8_t implausible; /* readings rejected as implausible */
    uint8_t safe_action; /* 1: the guard's fallback replaced the policy */
    uint8_t envelope;    /* 1: the safety envelope lowered the command */
} acc_report_t;

/* Bytes of storage a controller needs. */
size_t acc_controller_size(void);

/* The hidden width this library serves (both hidden layers). */
size_t acc_controller_hidden(void);

/* 1 when the library holds its model (built with ACC_MODEL), 0 when acc_controller_init takes one. */
int32_t acc_controller_builtin_model(void);

/* Initialises a controller in `storage` from the quantised model file `model` (NULL and 0 for a
 * library with a built-in model; a model given to one is ACC_ERR_MODEL); the safety envelope on
 * (envelope != 0, the deployed default) or off. ACC_OK or an error code. */
int32_t acc_controller_init(uint8_t *storage, size_t storage_len, const uint8_t *model, size_t model_len,
                            int32_t envelope);

/* One control step. Readings in SI units: ego speed v and lead speed v_lead in m/s, gap in m;
 * `valid` a mask of ACC_VALID_* (a NaN or infinite reading counts as invalid). Writes the
 * commanded acceleration in mm/s^2 (within +-2000) to *accel_mm_s2 and, when `report` is not
 * NULL, what the guard and the envelope did. ACC_OK or an error code; never traps. */
int32_t acc_controller_step(uint8_t *storage, float v, float v_lead, float gap, uint32_t valid,
                            int32_t *accel_mm_s2, acc_report_t *report);

#ifdef __cplusplus
}
#endif

#endif /* ACC_CONTROLLER_H */
