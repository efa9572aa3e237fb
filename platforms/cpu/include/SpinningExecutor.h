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
 * An Executor for the many short loops of an MD step: the calling thread runs part 0 itself and its
 * numThreads - 1 workers wait for the next loop by spinning, so handing a loop over costs about a microsecond
 * instead of the two thread wake-ups of OpenMM's ThreadPool (tens of microseconds each on a virtual machine,
 * several times per MD step of a vesicle in the solvent). A waiting thread pauses, then after YIELD_AFTER turns
 * yields its core at every turn (more threads than free cores still make progress); a worker that has had no
 * loop for SPIN_TIME sleeps until the next one (an idle Context does not keep cores busy).
 *
 * A loop has numThreads parts, but no more threads than the machine has cores run them (a thread then runs
 * several parts): a spinning thread must not wait for a core held by another. One executor per process and
 * thread count, shared by the kernels (shared()): two sets of spinning workers would take each other's cores. Loops handed over from several host threads at once run one after another. An exception
 * thrown by part k of a loop is thrown again by run() once every part has finished. Part k always runs as index
 * k, so results do not depend on which thread runs it.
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
            workers.emplace_back([this, k]() { work(k); });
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
        if (used > 1) {
            pending.store(used - 1);
            epoch.fetch_add(1); // publishes the job (sequentially consistent with the sleepers' count below)
            if (sleeping.load() > 0) {
                std::lock_guard<std::mutex> lock(sleepLock);
                wake.notify_all();
            }
        }
        runParts(0); // with one thread (a one-core machine), every part
        for (int turn = 1; pending.load(std::memory_order_acquire) > 0; turn++)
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

    /** Thread t runs parts t, t + used, t + 2 used, ... of the current loop. */
    void runParts(int thread) {
        for (int k = thread; k < count; k += used) {
            try {
                (*job)(k);
            }
            catch (...) {
                errors[k] = std::current_exception();
            }
        }
    }

    void work(int index) {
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
            runParts(index);
            pending.fetch_sub(1, std::memory_order_release);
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
    std::atomic<int> pending{0};     // workers still running the current loop
    std::atomic<int> sleeping{0};
    std::atomic<bool> stop{false};
    const std::function<void(int)>* job = nullptr;
};

} // namespace VesiclePlugin

#endif
