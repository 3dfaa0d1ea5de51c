/* Hot loops of the SUR IV tour planner (see _tsp.c). Plain declarations only: this file is
 * also the cffi cdef. Matrices are row-major n x n; a tour lists the n nodes in visiting
 * order and closes from its last node to its first. */

/* Length of the closed tour. */
double tsp_tour_length(int n, const double *d, const int *tour);

/* m ants by the random-proportional rule (eq. 10) on weights w = tau^alpha eta^beta, each
 * ant a starting at starts[a] and drawing its choices from u[a*n .. a*n+n-1] (uniform in
 * [0, 1)); cand is n x k nearest-neighbour lists (k = n - 1: exact eq. 10). Writes m tours
 * into tours (m x n). Returns 0, or -1 for bad sizes, -2 when out of memory (tours then
 * unspecified). */
int tsp_construct(int n, const double *w, const int *cand, int k, int m,
                  const int *starts, const double *u, int *tours);

/* Set-based PSO position update (S-PSO, Chen et al. 2010) from node start: at each node
 * the shortest arc to an unvisited node among (1) velocity arcs with possibility
 * v[cur*n+j] >= cut[cur], else (2) the current tour's arcs (xnext/xprev), else (3) the
 * nearest unvisited node (cand, n x k, then a scan). Writes n nodes into tour. Returns 0,
 * -1 for bad sizes, -2 when out of memory. */
int tsp_spso_construct(int n, const double *d, const int *cand, int k, const double *v,
                       const int *xnext, const int *xprev, int start, const double *cut,
                       int *tour);

/* 2-opt and Or-opt (segments of 1-3 nodes, either orientation) on neighbour lists cand
 * (n x k, nearest first) with a work queue of nodes to look at, first improvement, until
 * no move shortens the tour. Improves tour in place and returns its length; returns -1.0
 * when out of memory (tour unchanged). */
double tsp_local_search(int n, const double *d, const int *cand, int k, int use_2opt,
                        int use_oropt, int *tour);
