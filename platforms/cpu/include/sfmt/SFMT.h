// Debian's libopenmm-dev lacks sfmt/SFMT.h, which CpuPlatform.h includes (through CpuRandom.h) only to hold
// a pointer to an SFMT generator. A forward declaration is enough for that.
#ifndef VESICLE_SFMT_SHIM_H_
#define VESICLE_SFMT_SHIM_H_
namespace OpenMM_SFMT {
class SFMT;
}
#endif
