"""Bond flips sample exp(-U/kT) at the kT they are given: at two kT, the chain's mean energy against the exact
Boltzmann mean over the triangulations it visits (docs/model.md section 1)."""
import numpy as np
import openmm
import pytest

import openmmvesicle as ov

# A perturbed octahedron (6 vertices, 12 bonds): the flips visit a small set of triangulations at fixed positions.
X = np.array([[0.62, 0, 0.03], [-0.6, 0.02, 0], [0.01, 0.63, 0], [0, -0.61, 0.02], [0.02, 0, 0.6], [0, 0.01, -0.64]])
T = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]


def chain(kT, attempts=200000, blocks=20, seed=17):
    system = openmm.System()
    for _ in X:
        system.addParticle(1.0)
    force = ov.MembraneForce()
    for t in T:
        force.addTriangle(*t)
    # Energies spread over several kT at both temperatures (bending and area constraint only: no tethers at these
    # bond lengths), so the Boltzmann mean depends strongly on kT.
    force.setBendingRigidity(3.0)
    force.setAreaConstraint(20.0, 2.6)
    force.setBondFlips(kT, 1.0)
    force.setBondFlipSeed(seed)
    system.addForce(force)
    context = openmm.Context(system, openmm.VerletIntegrator(0.001), openmm.Platform.getPlatformByName("Reference"))
    context.setPositions(X)
    energy, canonical = {}, {}  # raw triangle list -> energy; canonical triangulation -> energy

    def key(triangles):
        t = np.array(triangles).reshape(-1, 3)
        t = np.array([np.roll(r, -int(np.argmin(r))) for r in t])  # each triangle from its smallest corner
        return tuple(map(tuple, t[np.lexsort(t.T[::-1])]))

    per_block = attempts // blocks
    means = []
    for _ in range(blocks):
        total = 0.0
        for _ in range(per_block):
            force.attemptBondFlips(context, 1)
            raw = tuple(force.getTrianglesInContext(context))
            e = energy.get(raw)
            if e is None:
                e = context.getState(getEnergy=True).getPotentialEnergy()._value
                energy[raw] = e
                canonical[key(raw)] = e
            total += e
        means.append(total / per_block)
    U = np.array(list(canonical.values()))
    w = np.exp(-(U - U.min()) / kT)
    exact = (U * w).sum() / w.sum()
    return np.mean(means), np.std(means, ddof=1) / np.sqrt(blocks), exact, U


@pytest.mark.parametrize("kT", [0.5, 2.0])
def test_flips_sample_the_boltzmann_mean_energy_at_their_kt(kT):
    mean, error, exact, U = chain(kT)
    assert len(U) >= 10
    # The chain's mean energy (20 blocks: its standard error) against the exact mean over the visited states;
    # 4 standard errors. The same mean for a sampler at 1.1 kT is (d<U>/dkT) 0.1 kT = Var(U)/kT^2 0.1 kT away:
    # that must be more than the tolerance, or the test could not tell a 10 % error in kT.
    w = np.exp(-(U - U.min()) / kT)
    variance = (U ** 2 * w).sum() / w.sum() - exact ** 2
    assert abs(mean - exact) < 4 * error, (mean, error, exact)
    assert variance / kT * 0.1 > 4 * error + abs(mean - exact), (variance, error)
