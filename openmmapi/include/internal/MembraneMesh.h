#ifndef VESICLE_MEMBRANE_MESH_H_
#define VESICLE_MEMBRANE_MESH_H_

#include "openmm/internal/windowsExport.h"
#include <vector>

namespace VesiclePlugin {

/**
 * The triangulation of all membranes of one MembraneForce, checked and indexed for the kernels.
 *
 * Vertices are renumbered locally: local vertex v is System particle particles[v]; the vertices,
 * triangles and bonds of membrane m are the contiguous ranges [membraneVertexBegin[m], ...[m+1]),
 * [membraneTriangleBegin[m], ...) and [membraneEdgeBegin[m], ...). Local triangle t is the force's triangle
 * forceTriangle[t] (the force lists triangles in its own order).
 *
 * build() and setTriangles() accept only closed, consistently oriented, connected 2-manifolds: every
 * bond is shared by exactly two triangles that run along it in opposite directions, and the triangles
 * around every vertex form one fan. Anything else raises an OpenMMException that names the problem.
 */
class OPENMM_EXPORT MembraneMesh {
public:
    /**
     * Check and index a triangulation.
     *
     * @param numParticles      the System's number of particles (indices must be below it)
     * @param numMembranes      the number of membranes; each needs at least one triangle
     * @param corners           3 System particle indices per triangle, counterclockwise seen from outside
     * @param membraneOfTriangle the membrane index of each triangle
     */
    void build(int numParticles, int numMembranes, const std::vector<int>& corners,
               const std::vector<int>& membraneOfTriangle);
    /**
     * Replace the triangles (System particle indices, in the force's triangle order) keeping each triangle's
     * membrane; each membrane must keep its vertices. The mesh is unchanged if this throws.
     */
    void setTriangles(const std::vector<int>& corners);
    /** The triangles as System particle indices, in the force's triangle order. */
    std::vector<int> getTriangles() const;

    int numVertices() const { return (int) particles.size(); }
    int numTriangles() const { return (int) triangleMembrane.size(); }
    int numEdges() const { return (int) edges.size() / 2; }

    int numMembranes = 0;
    std::vector<int> particles;           ///< local vertex -> System particle
    std::vector<int> vertexMembrane;      ///< membrane of each local vertex
    std::vector<int> membraneVertexBegin; ///< numMembranes + 1 offsets into the local vertices
    std::vector<int> triangles;           ///< 3 local vertex indices per local triangle
    std::vector<int> triangleMembrane;    ///< membrane of each local triangle
    std::vector<int> membraneTriangleBegin;
    std::vector<int> forceTriangle;       ///< local triangle -> index in the force
    std::vector<int> edges;               ///< 2 local vertex indices (i < j) per bond
    std::vector<int> membraneEdgeBegin;
    std::vector<int> vertexTriangleBegin; ///< CSR: the triangles around vertex v are
    std::vector<int> vertexTriangles;     ///< vertexTriangles[vertexTriangleBegin[v] .. [v+1]),
    std::vector<int> vertexCorner;        ///< v being their corner vertexCorner[...] (0, 1 or 2)

    /** Replace the local triangles (3 local vertex indices each) and rebuild bonds and adjacency, checking them. */
    void index(const std::vector<int>& localCorners);
};

} // namespace VesiclePlugin

#endif
