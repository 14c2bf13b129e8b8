// REMAPDP_EXACT_FLOAT: keeps a*b+c as two roundings inside a function, whatever the user's flags.
//
// The published views are bit-exact functions of numpy's float32/float64 arithmetic; a fused
// multiply-add (GCC contracts by default outside strict ISO modes, and with -march=native) changes
// a last bit, which moves a point across a voxel or pixel boundary.
#pragma once

#if defined(__clang__)
// Clang: the attribute is not available; REMAPDP_EXACT_FLOAT_BODY opens each such function body.
#define REMAPDP_EXACT_FLOAT
#define REMAPDP_EXACT_FLOAT_BODY _Pragma("clang fp contract(off)")
#elif defined(__GNUC__)
#define REMAPDP_EXACT_FLOAT __attribute__((optimize("fp-contract=off")))
#define REMAPDP_EXACT_FLOAT_BODY
#else
#define REMAPDP_EXACT_FLOAT
#define REMAPDP_EXACT_FLOAT_BODY
#endif
