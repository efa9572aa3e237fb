#ifndef VESICLE_CHECKPOINT_IO_H_
#define VESICLE_CHECKPOINT_IO_H_

#include "openmm/OpenMMException.h"
#include <cstddef>
#include <cstdint>
#include <string>
#include <istream>
#include <ostream>
#include <vector>

namespace VesiclePlugin {
namespace checkpoint {

/** Write a plain value in the machine's binary form. */
template <class T>
void write(std::ostream& out, const T& value) {
    out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

/** Read a plain value; a short stream raises an OpenMMException "MPCDIntegrator: the checkpoint is truncated". */
template <class T>
void read(std::istream& in, T& value) {
    in.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (!in)
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is truncated or not an MPCDIntegrator checkpoint");
}

/** Write a vector as its length and its elements. */
template <class T>
void writeVector(std::ostream& out, const std::vector<T>& a) {
    write(out, (int64_t) a.size());
    out.write(reinterpret_cast<const char*>(a.data()), a.size() * sizeof(T));
}

/** Read a vector written by writeVector(); a length outside [0, limit] means a corrupt checkpoint. */
template <class T>
void readVector(std::istream& in, std::vector<T>& a, int64_t limit) {
    int64_t n;
    read(in, n);
    if (n < 0 || n > limit)
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (an array of " + std::to_string(n) +
                                      " elements)");
    a.resize(n);
    in.read(reinterpret_cast<char*>(a.data()), n * sizeof(T));
    if (!in)
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is truncated");
}

/** The 64-bit FNV-1a hash of n bytes (the checksum of a checkpoint's payload). */
inline uint64_t checksum(const char* data, size_t n) {
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < n; i++) {
        h ^= (unsigned char) data[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

} // namespace checkpoint
} // namespace VesiclePlugin

#endif
