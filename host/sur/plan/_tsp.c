/* Hot loops of the SUR IV tour planner: ant tour construction and 2-opt + Or-opt.
 *
 * Built by `python -m sur.plan.build_ext` through cffi (API mode) into build/planner/.
 * Everything here is a pure function of its arguments: the caller owns every buffer,
 * the random numbers come from the caller's numpy Generator (so a seed fixes the result),
 * nothing is allocated except the scratch arrays of tsp_local_search, freed before return.
 *
 * Matrices are row-major n x n doubles. A tour is an array of the n node indices in
 * visiting order; the cycle closes from the last node back to the first.
 */
#include <stdlib.h>
#include <string.h>

#include "_tsp.h"

#define TSP_EPS 1e-12

double tsp_tour_length(int n, const double *d, const int *tour)
{
    double len = 0.0;
    for (int i = 0; i + 1 < n; ++i)
        len += d[(size_t)tour[i] * (size_t)n + (size_t)tour[i + 1]];
    if (n > 1)
        len += d[(size_t)tour[n - 1] * (size_t)n + (size_t)tour[0]];
    return len;
}

/* One ant: the random-proportional rule of eq. 10 with weights w = tau^alpha eta^beta.
 * cand (n x k) lists each node's nearest neighbours; the ant chooses among its unvisited
 * candidates in proportion to w, and only when all candidates are visited (or carry no
 * weight) among all unvisited nodes. With k = n - 1 this is exactly eq. 10. */
static void construct_one(int n, const double *w, const int *cand, int k, int start,
                          const double *u, unsigned char *visited, int *tour)
{
    memset(visited, 0, (size_t)n);
    int cur = start;
    tour[0] = cur;
    visited[cur] = 1;
    for (int step = 1; step < n; ++step) {
        const double *wr = w + (size_t)cur * (size_t)n;
        const int *cr = cand + (size_t)cur * (size_t)k;
        double total = 0.0;
        for (int c = 0; c < k; ++c)
            if (!visited[cr[c]])
                total += wr[cr[c]];
        int next = -1;
        if (total > 0.0) {
            double r = u[step] * total, acc = 0.0;
            for (int c = 0; c < k; ++c) {
                int j = cr[c];
                if (visited[j])
                    continue;
                acc += wr[j];
                next = j;
                if (acc >= r)
                    break;
            }
        } else {
            for (int j = 0; j < n; ++j)
                if (!visited[j])
                    total += wr[j];
            if (total > 0.0) {
                double r = u[step] * total, acc = 0.0;
                for (int j = 0; j < n; ++j) {
                    if (visited[j])
                        continue;
                    acc += wr[j];
                    next = j;
                    if (acc >= r)
                        break;
                }
            } else { /* every weight underflowed: take the first unvisited node */
                for (int j = 0; j < n && next < 0; ++j)
                    if (!visited[j])
                        next = j;
            }
        }
        tour[step] = next;
        visited[next] = 1;
        cur = next;
    }
}

int tsp_construct(int n, const double *w, const int *cand, int k, int m,
                  const int *starts, const double *u, int *tours)
{
    if (n < 1 || k < 1 || k > n - 1 + (n == 1) || m < 1)
        return -1;
    unsigned char *visited = malloc((size_t)n);
    if (!visited)
        return -2;
    for (int a = 0; a < m; ++a)
        construct_one(n, w, cand, k, starts[a], u + (size_t)a * (size_t)n, visited,
                      tours + (size_t)a * (size_t)n);
    free(visited);
    return 0;
}

/* Set-based PSO position update (Chen et al. 2010, S-PSO): build a tour node by node.
 * At node j take, among the unvisited k, first the arcs (j, k) of the velocity whose
 * possibility v[j*n+k] is at least cut[j] (a uniform draw per node), then the arcs of the
 * particle's current tour (xnext/xprev), then the nearest unvisited node; within a group
 * the shortest arc wins. */
int tsp_spso_construct(int n, const double *d, const int *cand, int k, const double *v,
                       const int *xnext, const int *xprev, int start, const double *cut,
                       int *tour)
{
    if (n < 1 || k < 1)
        return -1;
    unsigned char *visited = calloc((size_t)n, 1);
    if (!visited)
        return -2;
    int cur = start;
    tour[0] = cur;
    visited[cur] = 1;
    for (int step = 1; step < n; ++step) {
        const double *vr = v + (size_t)cur * (size_t)n;
        const double *dr = d + (size_t)cur * (size_t)n;
        int next = -1;
        double best = 0.0;
        for (int j = 0; j < n; ++j) {
            if (!visited[j] && vr[j] > 0.0 && vr[j] >= cut[cur] && (next < 0 || dr[j] < best)) {
                next = j;
                best = dr[j];
            }
        }
        if (next < 0) {
            int a = xnext[cur], b = xprev[cur];
            if (!visited[a])
                next = a;
            if (!visited[b] && (next < 0 || dr[b] < dr[next]))
                next = b;
        }
        if (next < 0) {
            const int *cr = cand + (size_t)cur * (size_t)k;
            for (int c = 0; c < k && next < 0; ++c)
                if (!visited[cr[c]])
                    next = cr[c];
        }
        if (next < 0) {
            for (int j = 0; j < n; ++j)
                if (!visited[j] && (next < 0 || dr[j] < best)) {
                    next = j;
                    best = dr[j];
                }
        }
        tour[step] = next;
        visited[next] = 1;
        cur = next;
    }
    free(visited);
    return 0;
}

/* ------------------------------------------------------------------ local search */

typedef struct {
    int n;
    const double *d;
    int *tour; /* tour[p] = node at position p */
    int *pos;  /* pos[v] = position of node v */
    int *queue;
    unsigned char *queued;
    int qhead, qlen;
} ls_state;

static inline double D(const ls_state *s, int a, int b)
{
    return s->d[(size_t)a * (size_t)s->n + (size_t)b];
}

static inline int succ(const ls_state *s, int v)
{
    int p = s->pos[v] + 1;
    return s->tour[p == s->n ? 0 : p];
}

static inline int pred(const ls_state *s, int v)
{
    int p = s->pos[v] - 1;
    return s->tour[p < 0 ? s->n - 1 : p];
}

static void push(ls_state *s, int v)
{
    if (s->queued[v])
        return;
    s->queued[v] = 1;
    int at = s->qhead + s->qlen;
    if (at >= s->n)
        at -= s->n;
    s->queue[at] = v;
    s->qlen++;
}

static int pop(ls_state *s)
{
    int v = s->queue[s->qhead];
    s->qhead = s->qhead + 1 == s->n ? 0 : s->qhead + 1;
    s->qlen--;
    s->queued[v] = 0;
    return v;
}

/* Reverse the path u -> ... -> v (following succ). Reverses the shorter side of the cycle;
 * the resulting cycle is the same either way (only the array's orientation differs). */
static void reverse_path(ls_state *s, int u, int v)
{
    int n = s->n;
    int i = s->pos[u], j = s->pos[v];
    int len = j - i;
    if (len < 0)
        len += n;
    len += 1;
    if (2 * len > n) {
        int ni = j + 1, nj = i - 1;
        i = ni == n ? 0 : ni;
        j = nj < 0 ? n - 1 : nj;
        len = n - len;
    }
    for (int t = 0; t < len / 2; ++t) {
        int a = s->tour[i], b = s->tour[j];
        s->tour[i] = b;
        s->pos[b] = i;
        s->tour[j] = a;
        s->pos[a] = j;
        if (++i == n)
            i = 0;
        if (--j < 0)
            j = n - 1;
    }
}

/* 2-opt around node a: new edge (a, c) for c in a's neighbour list. */
static int try_2opt(ls_state *s, const int *cand, int k, int a)
{
    for (int dir = 0; dir < 2; ++dir) {
        int an = dir == 0 ? succ(s, a) : pred(s, a);
        double d_a_an = D(s, a, an);
        for (int t = 0; t < k; ++t) {
            int c = cand[(size_t)a * (size_t)k + (size_t)t];
            double d_ac = D(s, a, c);
            if (d_ac >= d_a_an - TSP_EPS)
                break; /* gain criterion: the new edge must be shorter than the old one */
            int cn = dir == 0 ? succ(s, c) : pred(s, c);
            if (c == an || cn == a)
                continue;
            double delta = d_ac + D(s, an, cn) - d_a_an - D(s, c, cn);
            if (delta < -TSP_EPS) {
                if (dir == 0)
                    reverse_path(s, an, c); /* a an ... c cn -> a c ... an cn */
                else
                    reverse_path(s, a, cn); /* an a ... cn c -> an cn ... a c */
                push(s, a);
                push(s, an);
                push(s, c);
                push(s, cn);
                return 1;
            }
        }
    }
    return 0;
}

/* Move the segment at positions i .. i+L-1 so that it sits between c and succ(c),
 * reversed if rev. c and succ(c) are outside the segment. Shifts the shorter gap. */
static void move_segment(ls_state *s, int i, int L, int c, int rev)
{
    int n = s->n;
    int seg[3];
    for (int t = 0; t < L; ++t)
        seg[t] = s->tour[(i + t) % n];
    int k = s->pos[c];
    int g = k - (i + L - 1);
    g = ((g % n) + n) % n;    /* elements from after the segment up to c */
    int h = n - L - g;        /* elements from succ(c) up to before the segment */
    int base;
    if (g <= h) {
        for (int t = 0; t < g; ++t) {
            int v = s->tour[(i + L + t) % n];
            int p = (i + t) % n;
            s->tour[p] = v;
            s->pos[v] = p;
        }
        base = (i + g) % n;
    } else {
        for (int t = h - 1; t >= 0; --t) {
            int v = s->tour[(k + 1 + t) % n];
            int p = (k + 1 + t + L) % n;
            s->tour[p] = v;
            s->pos[v] = p;
        }
        base = (k + 1) % n;
    }
    for (int t = 0; t < L; ++t) {
        int v = rev ? seg[L - 1 - t] : seg[t];
        int p = (base + t) % n;
        s->tour[p] = v;
        s->pos[v] = p;
    }
}

/* Or-opt: move a segment of 1..3 nodes that starts or ends at a elsewhere, either way round. */
static int try_oropt(ls_state *s, const int *cand, int k, int a)
{
    int n = s->n;
    for (int L = 1; L <= 3 && L <= n - 3; ++L) {
        for (int end = 0; end < (L == 1 ? 1 : 2); ++end) {
            int i = s->pos[a];
            if (end) { /* a is the last node of the segment */
                i -= L - 1;
                if (i < 0)
                    i += n;
            }
            int s1 = s->tour[i], s2 = s->tour[(i + L - 1) % n];
            int p = pred(s, s1), nx = succ(s, s2);
            double gain_rm = D(s, p, s1) + D(s, s2, nx) - D(s, p, nx);
            if (gain_rm <= TSP_EPS)
                continue;
            for (int e = 0; e < 2; ++e) {
                int x = e == 0 ? s1 : s2; /* the segment end that becomes adjacent to c */
                for (int t = 0; t < k; ++t) {
                    int c = cand[(size_t)x * (size_t)k + (size_t)t];
                    double d_xc = D(s, x, c);
                    if (d_xc >= gain_rm - TSP_EPS)
                        break;
                    int pc = s->pos[c] - i;
                    if (pc < 0)
                        pc += n;
                    if (pc < L)
                        continue; /* c inside the segment */
                    for (int side = 0; side < 2; ++side) {
                        /* insert between (c, succ c) or between (pred c, c) */
                        int l = side == 0 ? c : pred(s, c);
                        int r = side == 0 ? succ(s, c) : c;
                        int pl = s->pos[l] - i, pr = s->pos[r] - i;
                        if (pl < 0)
                            pl += n;
                        if (pr < 0)
                            pr += n;
                        if (pl < L || pr < L)
                            continue;
                        /* orientation: l first then r; x must touch c */
                        int first, last, rev;
                        if (side == 0) { /* c = l: l x ... r */
                            first = x;
                            last = x == s1 ? s2 : s1;
                        } else {         /* c = r: l ... x r */
                            last = x;
                            first = x == s1 ? s2 : s1;
                        }
                        rev = first != s1;
                        double add = D(s, l, first) + D(s, last, r) - D(s, l, r);
                        if (add - gain_rm < -TSP_EPS) {
                            move_segment(s, i, L, l, rev);
                            push(s, p);
                            push(s, nx);
                            push(s, s1);
                            push(s, s2);
                            push(s, l);
                            push(s, r);
                            return 1;
                        }
                    }
                }
            }
        }
    }
    return 0;
}

double tsp_local_search(int n, const double *d, const int *cand, int k, int use_2opt,
                        int use_oropt, int *tour)
{
    if (n < 5 || k < 1)
        return tsp_tour_length(n, d, tour);
    ls_state s;
    s.n = n;
    s.d = d;
    s.tour = tour;
    s.pos = malloc(sizeof(int) * (size_t)n);
    s.queue = malloc(sizeof(int) * (size_t)n);
    s.queued = calloc((size_t)n, 1);
    if (!s.pos || !s.queue || !s.queued) {
        free(s.pos);
        free(s.queue);
        free(s.queued);
        return -1.0;
    }
    s.qhead = 0;
    s.qlen = 0;
    for (int p = 0; p < n; ++p)
        s.pos[tour[p]] = p;
    /* Work through the queue until it empties, then look at every node once more: a move
     * elsewhere can open an improving move at a node that is no longer queued. Stops after
     * a full pass without a move, so the result is a local optimum of the neighbourhood. */
    long moves;
    do {
        moves = 0;
        for (int p = 0; p < n; ++p)
            push(&s, s.tour[p]);
        while (s.qlen > 0) {
            int a = pop(&s);
            int moved = (use_2opt && try_2opt(&s, cand, k, a)) ||
                        (use_oropt && try_oropt(&s, cand, k, a));
            if (moved) {
                push(&s, a);
                ++moves;
            }
        }
    } while (moves > 0);
    free(s.pos);
    free(s.queue);
    free(s.queued);
    return tsp_tour_length(n, d, tour);
}
