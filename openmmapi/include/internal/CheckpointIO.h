#ifndef VESICLE_CHECKPOINT_IO_H_
#define VESICLE_CHECKPOINT_IO_H_

#include "openmm/OpenMMException.h"
#include <algorithm>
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

/**
 * Read a plain value; a short stream raises an OpenMMException "<who>: the checkpoint is truncated" (who names the
 * reader: "MPCDIntegrator", "MembraneForce").
 */
template <class T>
void read(std::istream& in, T& value, const char* who = "MPCDIntegrator") {
    in.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (!in)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is truncated, or not a checkpoint of " + who);
}

/** Write a vector as its length and its elements. */
template <class T>
void writeVector(std::ostream& out, const std::vector<T>& a) {
    write(out, (int64_t) a.size());
    out.write(reinterpret_cast<const char*>(a.data()), a.size() * sizeof(T));
}

/** Read a vector written by writeVector(); a length outside [0, limit] means a corrupt checkpoint. */
template <class T>
void readVector(std::istream& in, std::vector<T>& a, int64_t limit, const char* who = "MPCDIntegrator") {
    int64_t n;
    read(in, n, who);
    if (n < 0 || n > limit)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is corrupt (an array of " + std::to_string(n) +
                                      " elements)");
    a.resize(n);
    in.read(reinterpret_cast<char*>(a.data()), n * sizeof(T));
    if (!in)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is truncated");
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

/** The largest payload a frame may announce (1 TiB): a larger length means a corrupted frame. */
const uint64_t MAX_FRAME_LENGTH = uint64_t(1) << 40;

/**
 * Write payload in a frame: the magic number, the format version, the payload's length and its FNV-1a checksum
 * (8 bytes each, in the machine's byte order), then the payload. Every checkpoint of the plugin is framed so, so
 * that a damaged or truncated one is refused before anything is read from it (readFramed()).
 */
inline void writeFramed(std::ostream& out, uint64_t magic, int64_t format, const std::string& payload) {
    write(out, magic);
    write(out, format);
    write(out, (uint64_t) payload.size());
    write(out, checksum(payload.data(), payload.size()));
    out.write(payload.data(), payload.size());
}

/**
 * Read a frame written by writeFramed() and return its payload, after checking the magic number, the format
 * version, the length and the checksum. Each failure raises an OpenMMException that starts with who and says
 * "corrupted" (magic, version, length, checksum) or "truncated" (the stream ends early).
 */
inline std::string readFramed(std::istream& in, uint64_t magic, int64_t format, const char* who) {
    uint64_t m, length, sum;
    int64_t f;
    read(in, m, who);
    if (m != magic)
        throw OpenMM::OpenMMException(std::string(who) + ": not a checkpoint of " + who + ", or the checkpoint is corrupted");
    read(in, f, who);
    if (f != format)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is corrupted or of another format version (" +
                                      std::to_string(f) + "; this build reads " + std::to_string(format) + ")");
    read(in, length, who);
    read(in, sum, who);
    if (length > MAX_FRAME_LENGTH)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is corrupted (its length)");
    std::string bytes;
    // Read in pieces, so that a corrupted length on a short stream does not allocate its full size first.
    const uint64_t piece = uint64_t(1) << 24;
    for (uint64_t done = 0; done < length;) {
        const uint64_t n = std::min(piece, length - done);
        bytes.resize(done + n);
        in.read(&bytes[done], (std::streamsize) n);
        if (!in)
            throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is truncated");
        done += n;
    }
    if (checksum(bytes.data(), bytes.size()) != sum)
        throw OpenMM::OpenMMException(std::string(who) + ": the checkpoint is corrupted (its checksum does not match)");
    return bytes;
}

} // namespace checkpoint
} // namespace VesiclePlugin

#endif
