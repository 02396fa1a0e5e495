/* Point-triangle queries shared by the surface distances (recon/hfc_template), the mesh BVH
 * (rig/hfc_meshbvh) and the tests. */
#ifndef HFC_TRI_H
#define HFC_TRI_H

/* The point q of triangle (a, b, c) closest to p, edges and corners included (Ericson,
 * Real-Time Collision Detection, section 5.1.5: Voronoi regions of the corners, then the edges,
 * then the face). A triangle whose face test degenerates (zero area) gives corner a there. */
void hfc_tri_closest_point(const double p[3], const double a[3], const double b[3],
                           const double c[3], double q[3]);

/* Squared distance from p to hfc_tri_closest_point(p, a, b, c). */
double hfc_tri_dist2(const double p[3], const double a[3], const double b[3], const double c[3]);

#endif
