#ifndef VESICLE_SPINNING_EXECUTOR_H_
#define VESICLE_SPINNING_EXECUTOR_H_

#include "internal/Executor.h"
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unistd.h>
#include <vector>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace VesiclePlugin {

/**
 * An Executor for the many short loops of an MD step: the calling thread runs parts of each loop itself and its
 * numThreads - 1 workers wait for the next loop by spinning, so handing a loop over costs far less than the two
 * thread wake-ups of OpenMM's ThreadPool, and an MD step of a vesicle in the solvent hands over several loops
 * (measured: docs/performance.md, "Threads"). A waiting thread pauses, then after YIELD_AFTER turns
 * yields its core at every turn (more threads than free cores still make progress); a worker that has had no
 * loop for SPIN_TIME sleeps until the next one (an idle Context does not keep cores busy).
 *
 * A loop has numThreads parts, and each thread takes the next part not yet taken until none is left: the calling
 * thread never waits for a worker that has not started (one that is asleep, or whose core the system has given
 * to another process), only for parts already running. No more threads than the machine has cores run them: a
 * spinning thread must not wait for a core held by another. One executor per process and thread count, shared by
 * the kernels (shared()): two sets of spinning workers would take each other's cores. Loops handed over from
 * several host threads at once run one after another. An exception thrown by part k of a loop is thrown again by
 * run() once every part has finished. Part k always runs as index k, whichever thread takes it, so results do not
 * depend on which thread runs it.
 */
class SpinningExecutor : public Executor {
public:
    /** The executor of this process for numThreads threads (created on first use). */
    static std::shared_ptr<SpinningExecutor> shared(int numThreads) {
        static std::mutex lock;
        static std::map<int, std::weak_ptr<SpinningExecutor>> executors;
        std::lock_guard<std::mutex> guard(lock);
        std::shared_ptr<SpinningExecutor> executor = executors[numThreads].lock();
        // A process made by fork() has none of its parent's threads: it makes its own.
        if (!executor || executor->process != getpid()) {
            executor = std::make_shared<SpinningExecutor>(numThreads);
            executors[numThreads] = executor;
        }
        return executor;
    }

    explicit SpinningExecutor(int numThreads)
        : count(numThreads < 1 ? 1 : numThreads), used(std::min(count, (int) std::max(1u, std::thread::hardware_concurrency()))),
          errors(count), process(getpid()) {
        for (int k = 1; k < used; k++)
            workers.emplace_back([this]() { work(); });
    }

    ~SpinningExecutor() override {
        if (process != getpid()) {
            // A copy in a forked child: the threads are not there to be joined (or detached).
            new std::vector<std::thread>(std::move(workers));
            return;
        }
        {
            std::lock_guard<std::mutex> guard(sleepLock);
            stop = true;
        }
        wake.notify_all();
        for (std::thread& t : workers)
            t.join();
    }

    int numThreads() const override { return count; }

    void run(const std::function<void(int)>& fn) override {
        if (count == 1) {
            fn(0);
            return;
        }
        std::lock_guard<std::mutex> guard(callers);
        job = &fn;
        for (std::exception_ptr& e : errors)
            e = nullptr;
        finished.store(0, std::memory_order_relaxed);
        // Publishes the job and its errors: a part taken from the counter (acquire) sees them.
        next.store(0, std::memory_order_release);
        if (used > 1) {
            epoch.fetch_add(1); // wakes the workers (sequentially consistent with the sleepers' count below)
            if (sleeping.load() > 0) {
                std::lock_guard<std::mutex> lock(sleepLock);
                wake.notify_all();
            }
        }
        runParts(); // with one thread (a one-core machine), every part
        for (int turn = 1; finished.load(std::memory_order_acquire) < count; turn++)
            relax(turn);
        for (const std::exception_ptr& e : errors)
            if (e)
                std::rethrow_exception(e);
    }

private:
    static constexpr std::chrono::microseconds SPIN_TIME{200};
    static constexpr int YIELD_AFTER = 200;

    /**
     * One turn of a wait: a pause for the first turns, then the core is offered to other threads (with more
     * threads than free cores a spinning thread must not hold one that the thread it waits for needs).
     */
    static void relax(int turn) {
        if (turn > YIELD_AFTER) {
            std::this_thread::yield();
            return;
        }
#if defined(__x86_64__) || defined(__i386__)
        _mm_pause();
#endif
    }

    /**
     * Take the parts of the current loop not yet taken, one at a time, and run them. A part is taken only while
     * its loop is the current one: run() hands the next loop over only after every part of this one has finished.
     */
    void runParts() {
        for (int k = next.fetch_add(1, std::memory_order_acq_rel); k < count; k = next.fetch_add(1, std::memory_order_acq_rel)) {
            try {
                (*job)(k);
            }
            catch (...) {
                errors[k] = std::current_exception();
            }
            finished.fetch_add(1, std::memory_order_release);
        }
    }

    void work() {
        long long seen = 0;
        for (;;) {
            long long e = epoch.load();
            // Spin for the next loop, looking at the clock every 256 turns.
            auto start = std::chrono::steady_clock::now();
            for (int turn = 1; e == seen && !stop.load(std::memory_order_relaxed); turn++) {
                relax(turn);
                e = epoch.load();
                if (turn % 256 == 0 && std::chrono::steady_clock::now() - start > SPIN_TIME)
                    break;
            }
            if (e == seen) {
                std::unique_lock<std::mutex> lock(sleepLock);
                sleeping.fetch_add(1);
                wake.wait(lock, [&]() { return epoch.load() != seen || stop; });
                sleeping.fetch_sub(1);
                e = epoch.load();
            }
            if (stop)
                return;
            seen = e;
            runParts();
        }
    }

    const int count;  // parts per loop (numThreads())
    const int used;   // threads that run them: no more than the machine's cores, so that none waits for a core
    std::vector<std::thread> workers;
    std::vector<std::exception_ptr> errors;
    const pid_t process;
    std::mutex callers;   // one run() at a time
    std::mutex sleepLock; // with wake: the workers that sleep
    std::condition_variable wake;
    std::atomic<long long> epoch{0}; // counts the loops handed over
    // The next part of the current loop to be taken (count or more: none left), and the parts finished.
    std::atomic<int> next{1 << 30}, finished{0};
    std::atomic<int> sleeping{0};
    std::atomic<bool> stop{false};
    const std::function<void(int)>* job = nullptr;
};

} // namespace VesiclePlugin

#endif
