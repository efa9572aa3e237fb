#ifndef VESICLE_EXECUTOR_H_
#define VESICLE_EXECUTOR_H_

#include <functional>

namespace VesiclePlugin {

/**
 * How the kernels' loops are run: fn(threadIndex) on each of numThreads() threads, then wait. The base class
 * runs it inline on one thread (the Reference platform); the CPU platform runs it on its threads
 * (SpinningExecutor).
 */
struct Executor {
    virtual ~Executor() {}
    virtual int numThreads() const { return 1; }
    virtual void run(const std::function<void(int)>& fn) { fn(0); }
    /** Split [0, n) into numThreads nearly equal ranges and return range k. */
    static void splitRange(int n, int numThreads, int k, int& begin, int& end) {
        begin = (int) ((long long) n * k / numThreads);
        end = (int) ((long long) n * (k + 1) / numThreads);
    }
};

} // namespace VesiclePlugin

#endif
