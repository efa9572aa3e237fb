#include "internal/MembraneBounce.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <cmath>
#include <sstream>

using namespace VesiclePlugin;
using OpenMM::Vec3;

MembraneBounce::Bound MembraneBounce::Bound::of(const Vec3& a, const Vec3& b, const Vec3& c) {
    Bound t;
    t.centroid = (a + b + c) / 3.0;
    double r2 = 0;
    for (const Vec3* x : {&a, &b, &c}) {
        const Vec3 d = *x - t.centroid;
        r2 = std::max(r2, d.dot(d));
    }
    t.radius = std::sqrt(r2);
    const Vec3 m = (b - a).cross(c - a);
    const double mLength = std::sqrt(m.dot(m));
    t.normal = mLength > 0 ? m / mLength : Vec3();
    t.offset = t.normal.dot(a);
    t.a = a;
    t.ab = b - a;
    t.ac = c - a;
    t.abab = t.ab.dot(t.ab);
    t.abac = t.ab.dot(t.ac);
    t.acac = t.ac.dot(t.ac);
    return t;
}

namespace {

// The distance (nm) from a triangle at which a bounced particle is left, and the most bounces in one step.
constexpr double CLEARANCE = 1e-9;
constexpr int MAX_BOUNCES = 64;
// Below this many triangles setSurface() runs on one thread: handing work to the threads costs more.
constexpr int MIN_TRIANGLES_FOR_THREADS = 256;
// clearance() looks this far (nm) first.
constexpr double CLEARANCE_FIRST_LOOK = 0.2;
// How far (nm) the solvent that may meet a membrane can be from it: its path in a collision interval plus the
// near-membrane margin, rounded up.
constexpr double PERIODIC_REACH = 1.0;

// Roots of c0 + c1 t + c2 t^2 + c3 t^3 in (lo, hi], smallest first (all of them: the path can cross a triangle's
// plane outside the triangle first and inside it later): split at the critical points, then bisect every
// interval with a sign change.
int cubicRoots(const double c[4], double lo, double hi, double* roots) {
    auto f = [&](double t) { return ((c[3] * t + c[2]) * t + c[1]) * t + c[0]; };
    double cuts[4] = {lo, hi, hi, hi};
    int numCuts = 1;
    // f'(t) = c1 + 2 c2 t + 3 c3 t^2. Its roots by the numerically stable form q = -(B + sign(B) sqrt(disc))/2,
    // r1 = q/A, r2 = C/q: the textbook formula loses the small root to cancellation when |A C| << B^2, which
    // is the usual case here (t is a fraction of a picosecond), and a misplaced cut could hide a sign change.
    const double A = 3 * c[3], B = 2 * c[2], C = c[1];
    double critical[2];
    int numCritical = 0;
    if (A != 0) {
        const double disc = B * B - 4 * A * C;
        if (disc > 0) {
            const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
            critical[numCritical++] = q / A;
            if (q != 0)
                critical[numCritical++] = C / q;
        }
    }
    else if (B != 0)
        critical[numCritical++] = -C / B;
    if (numCritical == 2 && critical[0] > critical[1])
        std::swap(critical[0], critical[1]);
    for (int k = 0; k < numCritical; k++)
        if (critical[k] > lo && critical[k] < hi)
            cuts[numCuts++] = critical[k];
    cuts[numCuts++] = hi;
    int n = 0;
    for (int k = 0; k + 1 < numCuts; k++) {
        double a = cuts[k], b = cuts[k + 1];
        double fa = f(a), fb = f(b);
        if (k == 0 && fa == 0)
            fa = f(a + 1e-12 * (b - a)); // a root at the start itself is the contact we just left
        if (fb == 0) {
            roots[n++] = b;
            continue;
        }
        if ((fa < 0) == (fb < 0))
            continue;
        // Regula falsi with the Illinois modification (the bracket always holds a sign change), ending when the
        // bracket is below 1e-14 of the interval: far below the 1e-9 nm clearance at any speed.
        const double tolerance = 1e-14 * (hi - lo);
        int side = 0;
        for (int it = 0; it < 100 && b - a > tolerance; it++) {
            double m = (a * fb - b * fa) / (fb - fa);
            if (!(m > a && m < b))
                m = 0.5 * (a + b);
            const double fm = f(m);
            if (fm == 0) {
                a = b = m;
                break;
            }
            if ((fm < 0) == (fa < 0)) {
                a = m;
                fa = fm;
                if (side == -1)
                    fb *= 0.5;
                side = -1;
            }
            else {
                b = m;
                fb = fm;
                if (side == 1)
                    fa *= 0.5;
                side = 1;
            }
        }
        roots[n++] = 0.5 * (a + b);
    }
    return n;
}

inline int fastFloor(double x) {
    return MembraneBounce::fastFloor(x);
}

inline double imageShift(double x, double c, double L, double inverseL) {
    return MembraneBounce::imageShift(x, c, L, inverseL);
}

} // namespace

void MembraneBounce::checkFits(const Vec3& lo, const Vec3& hi, const Vec3& box, bool shearedZ) {
    // The solvent is compared with the membrane at its periodic image nearest the membrane's centre: that image
    // must be unique for every particle within reach, and with Lees–Edwards shear the membrane must not reach
    // the sheared z boundary (its images there are shifted along x).
    static const char* axes = "xyz";
    for (int d = 0; d < 3; d++) {
        const double extent = hi[d] - lo[d];
        if (extent + 2 * PERIODIC_REACH >= box[d]) {
            std::ostringstream message;
            message << "MPCDIntegrator: a membrane spans " << extent << " nm along " << axes[d]
                    << ", too much for the periodic box of " << box[d] << " nm (the solvent near it would meet its "
                    << "periodic image): keep every membrane below the box length less " << 2 * PERIODIC_REACH
                    << " nm along each axis (use a larger box)";
            throw OpenMM::OpenMMException(message.str());
        }
    }
    if (shearedZ && (lo[2] < PERIODIC_REACH || hi[2] > box[2] - PERIODIC_REACH)) {
        std::ostringstream message;
        message << "MPCDIntegrator: a membrane reaches the Lees-Edwards boundary (its vertices span z = " << lo[2]
                << " to " << hi[2] << " nm; they must stay within " << PERIODIC_REACH << " nm of neither z = 0 nor z = "
                << box[2] << " nm)";
        throw OpenMM::OpenMMException(message.str());
    }
}

void MembraneBounce::setSurface(const std::vector<int>& newCorners, const std::vector<Vec3>& start,
                                const std::vector<Vec3>& end, double interval, const Vec3& boxLengths, double size,
                                bool shearedZ, int dilation, Executor* threads) {
    corners = newCorners;
    h = interval;
    box = boxLengths;
    for (int d = 0; d < 3; d++)
        inverseBox[d] = 1.0 / box[d];
    cellSize = size;
    inverseCell = 1.0 / size;
    cellStart.clear();
    cellTriangles.clear();
    reachDilation = 0;
    uniqueReach_ = INFINITY;
    if (corners.empty())
        return;
    a0 = start;
    da.resize(start.size());
    for (int p : corners)
        da[p] = (end[p] - start[p]) / h;
    const int numTriangles = (int) corners.size() / 3;
    Executor serial;
    Executor& run = threads != nullptr && numTriangles >= MIN_TRIANGLES_FOR_THREADS ? *threads : serial;
    const int numThreads = run.numThreads();
    quick.resize(numTriangles);
    bound.resize(numTriangles);
    partLo.resize(numThreads);
    partHi.resize(numThreads);
    // 1. Each thread a range of the triangles: the box each sweeps, its planes and bounding sphere; the box of
    //    them all (a minimum and maximum, the same whatever the split).
    run.run([&](int part) {
        int begin, stop;
        Executor::splitRange(numTriangles, numThreads, part, begin, stop);
        Vec3 plo(INFINITY, INFINITY, INFINITY), phi(-INFINITY, -INFINITY, -INFINITY);
        for (int t = begin; t < stop; t++) {
            const int* c = &corners[3 * t];
            Vec3 tlo = start[c[0]], thi = tlo;
            for (int k = 0; k < 3; k++)
                for (const Vec3& x : {start[c[k]], end[c[k]]})
                    for (int d = 0; d < 3; d++) {
                        tlo[d] = std::min(tlo[d], x[d]);
                        thi[d] = std::max(thi[d], x[d]);
                    }
            for (int d = 0; d < 3; d++) {
                plo[d] = std::min(plo[d], tlo[d]);
                phi[d] = std::max(phi[d], thi[d]);
            }
            Quick& q = quick[t];
            q.lo = tlo;
            q.hi = thi;
            const Vec3 n = (start[c[1]] - start[c[0]]).cross(start[c[2]] - start[c[0]]);
            const double length = std::sqrt(n.dot(n));
            q.normal = length > 0 ? n / length : Vec3();
            q.offset = q.normal.dot(start[c[0]]);
            q.speed = std::sqrt(std::max({da[c[0]].dot(da[c[0]]), da[c[1]].dot(da[c[1]]), da[c[2]].dot(da[c[2]])}));
            // For clearance(): the triangle at the step's end, its plane and bounding sphere.
            bound[t] = Bound::of(end[c[0]], end[c[1]], end[c[2]]);
        }
        partLo[part] = plo;
        partHi[part] = phi;
    });
    lo = partLo[0];
    hi = partHi[0];
    for (int part = 1; part < numThreads; part++)
        for (int d = 0; d < 3; d++) {
            lo[d] = std::min(lo[d], partLo[part][d]);
            hi[d] = std::max(hi[d], partHi[part][d]);
        }
    centre = (lo + hi) * 0.5;
    checkFits(lo, hi, box, shearedZ);
    // Within this distance of the membrane's box a particle has one periodic image (the one nearest the box's
    // centre, which mayHit(), clearance() and bounce() take): any other is farther, as is any path across a sheared
    // z boundary.
    for (int d = 0; d < 3; d++)
        uniqueReach_ = std::min(uniqueReach_, d == 2 && shearedZ ? std::min(lo[2], box[2] - hi[2])
                                                                  : 0.5 * (box[d] - (hi[d] - lo[d])));
    nx = (int) ((hi[0] - lo[0]) * inverseCell) + 1;
    ny = (int) ((hi[1] - lo[1]) * inverseCell) + 1;
    nz = (int) ((hi[2] - lo[2]) * inverseCell) + 1;
    const int numCells = nx * ny * nz, layer = nx * ny;
    // 2. Each triangle goes into the cells its swept box touches. Each thread takes a slab of z layers and all
    //    the triangles that reach into it, in their order (so every cell's list is the same whatever the split):
    //    it counts them per cell, then (after the slabs' totals are known) fills its cells.
    cellStart.resize(numCells + 1);
    slabTotal.assign(numThreads + 1, 0);
    const int gx = nx, gy = ny, gz = nz;
    const double gridLo[3] = {lo[0], lo[1], lo[2]}, inverse = inverseCell;
    const Quick* triangles = quick.data();
    auto forCells = [=](int t, int zBegin, int zEnd, auto&& fn) {
        const Vec3& tlo = triangles[t].lo;
        const Vec3& thi = triangles[t].hi;
        const int z0 = std::max(zBegin, (int) ((tlo[2] - gridLo[2]) * inverse)),
                  z1 = std::min(std::min(gz, zEnd) - 1, (int) ((thi[2] - gridLo[2]) * inverse));
        if (z0 > z1)
            return;
        const int x0 = (int) ((tlo[0] - gridLo[0]) * inverse), x1 = std::min(gx - 1, (int) ((thi[0] - gridLo[0]) * inverse));
        const int y0 = (int) ((tlo[1] - gridLo[1]) * inverse), y1 = std::min(gy - 1, (int) ((thi[1] - gridLo[1]) * inverse));
        for (int z = z0; z <= z1; z++)
            for (int y = y0; y <= y1; y++) {
                const int row = (z * gy + y) * gx;
                for (int x = x0; x <= x1; x++)
                    fn(row + x);
            }
    };
    int* const starts = cellStart.data();
    run.run([&](int part) {
        int zBegin, zEnd;
        Executor::splitRange(gz, numThreads, part, zBegin, zEnd);
        std::fill(starts + zBegin * layer, starts + zEnd * layer, 0);
        for (int t = 0; t < numTriangles; t++)
            forCells(t, zBegin, zEnd, [starts](int c) { starts[c]++; });
        // Counts into starts within the slab.
        int sum = 0;
        for (int c = zBegin * layer; c < zEnd * layer; c++) {
            const int n = starts[c];
            starts[c] = sum;
            sum += n;
        }
        slabTotal[part + 1] = sum;
    });
    for (int part = 0; part < numThreads; part++)
        slabTotal[part + 1] += slabTotal[part];
    cellStart[numCells] = slabTotal[numThreads];
    cellTriangles.resize(slabTotal[numThreads]);
    fill.resize(numCells);
    int* const next = fill.data();
    int* const lists = cellTriangles.data();
    run.run([&](int part) {
        int zBegin, zEnd;
        Executor::splitRange(gz, numThreads, part, zBegin, zEnd);
        const int base = slabTotal[part];
        for (int c = zBegin * layer; c < zEnd * layer; c++)
            next[c] = starts[c] += base;
        for (int t = 0; t < numTriangles; t++)
            forCells(t, zBegin, zEnd, [next, lists, t](int c) { lists[next[c]++] = t; });
    });
    if (dilation <= 0)
        return;
    // Whether a cell lies within k cells (along every axis) of one that holds a triangle, for k = 1 ... dilation:
    // a path no longer than k cells from a point in cell c can only reach triangles of those cells. Each mask is
    // the one before widened by a cell: three passes of a 1-D maximum filter, each thread a slab of z layers.
    reachDilation = dilation;
    std::vector<char> pass(numCells);
    const int stride[3] = {1, nx, nx * ny}, extent[3] = {nx, ny, nz};
    auto grow = [&](std::vector<char>& mask) {
        for (int axis = 0; axis < 3; axis++) {
            const int step = stride[axis], last = extent[axis] - 1;
            const char* const in = mask.data();
            char* const out = pass.data();
            run.run([=](int part) {
                int zBegin, zEnd;
                Executor::splitRange(gz, numThreads, part, zBegin, zEnd);
                int c = zBegin * layer;
                for (int z = zBegin; z < zEnd; z++)
                    for (int y = 0; y < gy; y++)
                        for (int x = 0; x < gx; x++, c++) {
                            const int coordinate = axis == 0 ? x : axis == 1 ? y : z;
                            out[c] = in[c] | (coordinate > 0 ? in[c - step] : 0) | (coordinate < last ? in[c + step] : 0);
                        }
            });
            mask.swap(pass);
        }
    };
    within.resize(dilation);
    std::vector<char> mask(numCells);
    for (int c = 0; c < numCells; c++)
        mask[c] = cellStart[c + 1] > cellStart[c];
    for (int k = 0; k < dilation; k++) {
        grow(mask);
        within[k] = mask;
    }
}

template <class F>
void MembraneBounce::forEachTriangleIn(const Vec3& a, const Vec3& b, Scratch& scratch, F&& visit, bool sameQuery) const {
    if (!sameQuery) {
        if (scratch.stamp.size() != corners.size() / 3)
            scratch.stamp.assign(corners.size() / 3, -1);
        scratch.query++;
    }
    int x0, x1, y0, y1, z0, z1;
    cellRange(a, b, x0, x1, y0, y1, z0, z1);
    if (x0 > x1)
        return; // the box lies beyond the grid along x
    // The lists of a row of cells lie one after another: one loop per row.
    for (int z = z0; z <= z1; z++)
        for (int y = y0; y <= y1; y++) {
            const int row = (z * ny + y) * nx;
            for (int k = cellStart[row + x0], last = cellStart[row + x1 + 1]; k < last; k++) {
                const int t = cellTriangles[k];
                if (scratch.stamp[t] == scratch.query)
                    continue;
                scratch.stamp[t] = scratch.query;
                visit(t);
            }
        }
}

double MembraneBounce::clearance(const double* p0, double cap, Scratch& scratch, int* hint) const {
    const int hinted = hint != nullptr ? *hint : -1;
    if (hint != nullptr)
        *hint = -1;
    if (corners.empty())
        return cap;
    Vec3 x;
    for (int d = 0; d < 3; d++)
        x[d] = p0[d] + imageShift(p0[d], centre[d], box[d], inverseBox[d]);
    // No triangle within k cells of the particle's (k cells cover the cap): every triangle is farther than cap.
    const double capCells = std::ceil(cap * inverseCell);
    if (capCells <= reachDilation) {
        const int cx = fastFloor((x[0] - lo[0]) * inverseCell), cy = fastFloor((x[1] - lo[1]) * inverseCell),
                  cz = fastFloor((x[2] - lo[2]) * inverseCell);
        // More than k cells outside the grid (which spans the triangles) along an axis: farther than k cells from
        // every triangle. (Closer outside the grid, the search below: a triangle at its edge may be within cap.)
        const int k = (int) capCells;
        if (cx < -k || cy < -k || cz < -k || cx >= nx + k || cy >= ny + k || cz >= nz + k)
            return cap;
        const int kx = std::min(nx - 1, std::max(0, cx)), ky = std::min(ny - 1, std::max(0, cy)),
                  kz = std::min(nz - 1, std::max(0, cz));
        if (cx == kx && cy == ky && cz == kz && !within[std::max(0, (int) capCells - 1)][(kz * ny + ky) * nx + kx])
            return cap;
    }
    // The triangles whose boxes touch the cells within cap of the particle: the others are farther than cap.
    // A hinted triangle's distance d narrows that to the cells within d (the nearer triangles touch them). Then
    // first those within a short distance (most particles looked at are that close to the surface): a triangle
    // nearer than the nearest found so far touches a cell within that distance, so if one was found nearer than
    // the short distance, none was missed; else the rest of the box, to the nearest so far. The result is the
    // smallest distance of the triangles within it, whatever the hint.
    double best = cap;
    int bestTriangle = -1;
    auto nearest = [&](int t) {
        // The bound is the larger of the two distances: a plane distance of best or more cannot lower it.
        const Bound& b = bound[t];
        const double plane = std::abs(b.normal.dot(x) - b.offset);
        if (plane >= best)
            return;
        // The bounding sphere's distance, |x - centroid| - radius, compared without the square root.
        const Vec3 d = x - b.centroid;
        const double d2 = d.dot(d), reach = best + b.radius;
        if (d2 >= reach * reach)
            return;
        // The exact distance (a degenerate triangle, if one could arise, falls back to the two bounds).
        const double exact = b.distance(x, plane);
        const double distance = exact >= 0 ? exact : std::max(plane, std::sqrt(d2) - b.radius);
        if (distance < best) {
            best = distance;
            bestTriangle = t;
        }
    };
    if (hinted >= 0 && hinted < (int) bound.size())
        nearest(hinted);
    const double searched = best;
    const double first = std::min(searched, CLEARANCE_FIRST_LOOK);
    forEachTriangleIn(x - Vec3(first, first, first), x + Vec3(first, first, first), scratch, nearest);
    if (best >= first && first < searched)
        forEachTriangleIn(x - Vec3(best, best, best), x + Vec3(best, best, best), scratch, nearest, true);
    if (hint != nullptr)
        *hint = bestTriangle;
    // Less a margin for the rounding of the distance (positions of order 10^2 nm, relative error ~1e-16).
    return best >= cap ? cap : std::max(0.0, best - 1e-10);
}

bool MembraneBounce::mayHitCells(const double* x, double reach) const {
    // The narrowest mask that covers the reach: a point within reach of a triangle's box is at most
    // ceil(reach / cell size) cells from a cell that the box touches, along each axis.
    const double cells = std::ceil(reach * inverseCell);
    if (reachDilation > 0 && cells <= reachDilation) {
        const int cx = std::min(nx - 1, std::max(0, fastFloor((x[0] - lo[0]) * inverseCell)));
        const int cy = std::min(ny - 1, std::max(0, fastFloor((x[1] - lo[1]) * inverseCell)));
        const int cz = std::min(nz - 1, std::max(0, fastFloor((x[2] - lo[2]) * inverseCell)));
        return within[std::max(0, (int) cells - 1)][(cz * ny + cy) * nx + cx] != 0;
    }
    // Only cells that hold triangles count: the particle must be within reach of one.
    int x0, x1, y0, y1, z0, z1;
    cellRange(Vec3(x[0] - reach, x[1] - reach, x[2] - reach), Vec3(x[0] + reach, x[1] + reach, x[2] + reach),
              x0, x1, y0, y1, z0, z1);
    if (x0 > x1)
        return false; // the box lies beyond the grid along x
    // The lists of a row of cells lie one after another: a row holds a triangle if its lists are not all empty.
    for (int z = z0; z <= z1; z++)
        for (int y = y0; y <= y1; y++) {
            const int row = (z * ny + y) * nx;
            if (cellStart[row + x1 + 1] > cellStart[row + x0])
                return true;
        }
    return false;
}

void MembraneBounce::cellRange(const Vec3& a, const Vec3& b, int& x0, int& x1, int& y0, int& y1, int& z0,
                               int& z1) const {
    x0 = std::max(0, fastFloor((a[0] - lo[0]) * inverseCell));
    x1 = std::min(nx - 1, fastFloor((b[0] - lo[0]) * inverseCell));
    y0 = std::max(0, fastFloor((a[1] - lo[1]) * inverseCell));
    y1 = std::min(ny - 1, fastFloor((b[1] - lo[1]) * inverseCell));
    z0 = std::max(0, fastFloor((a[2] - lo[2]) * inverseCell));
    z1 = std::min(nz - 1, fastFloor((b[2] - lo[2]) * inverseCell));
}

bool MembraneBounce::firstContact(const Vec3& p0, const Vec3& v, double tMin, int& triangle, double& time,
                                  double* weights, Scratch& scratch) const {
    // Grid cells covered by the rest of the path.
    Vec3 plo = p0 + v * tMin, phi = plo;
    const Vec3 pend = p0 + v * h;
    for (int d = 0; d < 3; d++) {
        plo[d] = std::min(plo[d], pend[d]);
        phi[d] = std::max(phi[d], pend[d]);
    }
    time = h;
    triangle = -1;
    const double speed = std::sqrt(v.dot(v));
    forEachTriangleIn(plo, phi, scratch, [&](int t) {
        // Quick rejections: the path's box must overlap the box the triangle sweeps, and the
        // triangle's points move no faster than its fastest vertex, so the particle
        // (at distance d from the triangle's plane at time 0, at its position at tMin) can only reach
        // it if d <= vmax time + |v| (time - tMin).
        const Quick& q = quick[t];
        const Vec3& tlo = q.lo;
        const Vec3& thi = q.hi;
        if (plo[0] > thi[0] || plo[1] > thi[1] || plo[2] > thi[2] || phi[0] < tlo[0] || phi[1] < tlo[1] ||
            phi[2] < tlo[2])
            return;
        const double distance = std::abs(q.normal.dot(p0 + v * tMin) - q.offset);
        if (distance > q.speed * time + speed * (time - tMin) + 1e-12)
            return;
        const int ia = corners[3 * t], ib = corners[3 * t + 1], ic = corners[3 * t + 2];
        // Relative to the particle: a(t) = (A0 - p0) + (dA - v) t, and so on.
        const Vec3 ra0 = a0[ia] - p0, ra1 = da[ia] - v;
        const Vec3 u0 = a0[ib] - a0[ia], u1 = da[ib] - da[ia];
        const Vec3 w0 = a0[ic] - a0[ia], w1 = da[ic] - da[ia];
        const Vec3 n0 = u0.cross(w0);
        const Vec3 n1 = u0.cross(w1) + u1.cross(w0), n2 = u1.cross(w1);
        const double coefficients[4] = {n0.dot(ra0), n0.dot(ra1) + n1.dot(ra0), n1.dot(ra1) + n2.dot(ra0),
                                        n2.dot(ra1)};
        double roots[3];
        const int numRoots = cubicRoots(coefficients, tMin, time, roots);
        // The first time the particle is in the plane and inside the triangle.
        double tc = -1, wa = 0, wb = 0, wc = 0;
        for (int r = 0; r < numRoots && tc < 0; r++) {
            const double tr = roots[r];
            // Barycentric coordinates of the particle in the triangle at tr.
            const Vec3 A = a0[ia] + da[ia] * tr, B = a0[ib] + da[ib] * tr, C = a0[ic] + da[ic] * tr;
            const Vec3 P = p0 + v * tr;
            const Vec3 e1 = B - A, e2 = C - A, q = P - A;
            const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2), q1 = q.dot(e1), q2 = q.dot(e2);
            const double det = d11 * d22 - d12 * d12;
            if (!(det > 0))
                continue;
            const double b = (d22 * q1 - d12 * q2) / det, c = (d11 * q2 - d12 * q1) / det, a = 1 - b - c;
            const double eps = 1e-10;
            if (a < -eps || b < -eps || c < -eps)
                continue;
            tc = tr, wa = a, wb = b, wc = c;
        }
        if (tc < 0)
            return;
        time = tc;
        triangle = t;
        weights[0] = wa;
        weights[1] = wb;
        weights[2] = wc;
    });
    return triangle >= 0;
}

int MembraneBounce::bounce(double* p, double* v, double& t, Scratch& scratch, std::vector<Contact>& contacts) const {
    // Work in the membrane's frame: the periodic image of the particle nearest the membrane's centre.
    Vec3 shift;
    for (int d = 0; d < 3; d++) {
        shift[d] = imageShift(p[d], centre[d], box[d], inverseBox[d]);
    }
    Vec3 start = Vec3(p[0], p[1], p[2]) + shift, vel(v[0], v[1], v[2]);
    // The path from start, with velocity vel, began at time t0; p0 is where it would have been at time 0.
    double t0 = t;
    int bounces = 0;
    bool stuck = true; // until the search finds no further contact
    // The last contact: its triangle, barycentric weights and the side of it the particle is on.
    int lastTriangle = -1;
    double lastWeights[3] = {0, 0, 0}, lastSide = 0;
    for (; bounces < MAX_BOUNCES; bounces++) {
        const Vec3 p0 = start - vel * t0;
        int triangle;
        double time, w[3];
        // The particle left its last contact a distance CLEARANCE off the triangle, so the search can start at
        // that contact: the distance to the plane there is far above round-off and has the right sign.
        if (!firstContact(p0, vel, t0, triangle, time, w, scratch)) {
            stuck = false;
            break;
        }
        const int* c = &corners[3 * triangle];
        // The velocity of the contact point as the triangle moves linearly over the step; the path is reflected
        // relative to it, so the particle leaves the triangle at the speed it came in with (relative to the
        // moving surface) and cannot meet it again at once.
        const Vec3 contactVelocity = da[c[0]] * w[0] + da[c[1]] * w[1] + da[c[2]] * w[2];
        const Vec3 newVel = contactVelocity * 2.0 - vel;
        contacts.push_back(Contact{{c[0], c[1], c[2]}, {w[0], w[1], w[2]}});
        // Put the particle a hair off the triangle on the side it came from (the relative velocity was
        // pointing through it), so that no later test can take it for the other side.
        const Vec3 A = a0[c[0]] + da[c[0]] * time, B = a0[c[1]] + da[c[1]] * time, C = a0[c[2]] + da[c[2]] * time;
        Vec3 n = (B - A).cross(C - A);
        n /= std::sqrt(n.dot(n));
        const double side = n.dot(vel - contactVelocity) < 0 ? 1.0 : -1.0;
        start = p0 + vel * time + n * (side * CLEARANCE);
        vel = newVel;
        t0 = time;
        lastTriangle = triangle;
        lastSide = side;
        for (int k = 0; k < 3; k++)
            lastWeights[k] = w[k];
    }
    if (stuck) {
        // The particle keeps meeting the membrane (surfaces squeezing it): for the rest of the step it rides with
        // its last contact point, on its side of that triangle (waiting where it was would let the triangle,
        // still moving, pass it), and is tested again in the next step.
        const int* c = &corners[3 * lastTriangle];
        Vec3 at[3];
        for (int k = 0; k < 3; k++)
            at[k] = a0[c[k]] + da[c[k]] * h;
        Vec3 n = (at[1] - at[0]).cross(at[2] - at[0]);
        n /= std::sqrt(n.dot(n));
        start = at[0] * lastWeights[0] + at[1] * lastWeights[1] + at[2] * lastWeights[2] + n * (lastSide * CLEARANCE);
        vel = da[c[0]] * lastWeights[0] + da[c[1]] * lastWeights[1] + da[c[2]] * lastWeights[2];
        t0 = h;
    }
    t = t0;
    for (int d = 0; d < 3; d++) {
        p[d] = start[d] - shift[d];
        v[d] = vel[d];
    }
    return bounces;
}
