/* The C ABI's test program (run by tests/c_program.rs, also under valgrind).
 *
 *   sslf_test ROOM.sslf EXPECTED.bin TRUNCATED.sslf DAMAGED.sslf [quick]
 *
 * Opens ROOM.sslf, reads its mesh, makes every query of include/sslf.h single and batched,
 * also from 4 threads at once on one handle, and compares each answer to the bit with the Rust
 * reader's answers in EXPECTED.bin (written by tests/c_program.rs, same layout); checks the
 * error codes of bad arguments and of a missing, a truncated and a damaged file. Prints
 * "sslf_test: all checks passed" and exits 0, else names the first failures and exits 1.
 * With "quick" (under valgrind), each query alone is asked for one query in 8 and the threads
 * run each batch once instead of 3 times: every code path, a tenth of the work. */
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sslf.h"

static int failures = 0;
/* Ask one query alone in `stride`; each thread runs its batches `rounds` times. */
static uint32_t stride = 1;
static int rounds = 3;

#define CHECK(cond, ...)                                          \
    do {                                                          \
        if (!(cond)) {                                            \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);  \
            fprintf(stderr, __VA_ARGS__);                         \
            fprintf(stderr, " [last error: %s]\n", sslf_last_error()); \
            failures++;                                           \
        }                                                         \
    } while (0)

/* The expected-answers file, read through a cursor. */
typedef struct {
    unsigned char *data;
    size_t len, at;
} reader;

static const void *take(reader *r, size_t bytes) {
    size_t padded = (bytes + 3) & ~(size_t)3;
    if (r->at + padded > r->len) {
        fprintf(stderr, "expected file ends early\n");
        exit(2);
    }
    const void *p = r->data + r->at;
    r->at += padded;
    return p;
}
static uint32_t u32(reader *r) {
    uint32_t v;
    memcpy(&v, take(r, 4), 4);
    return v;
}
static float f32(reader *r) {
    float v;
    memcpy(&v, take(r, 4), 4);
    return v;
}
/* A copy of `count` values of `size` bytes (freed by the caller). */
static void *array(reader *r, size_t count, size_t size) {
    void *p = malloc(count * size + 1);
    memcpy(p, take(r, count * size), count * size);
    return p;
}

/* One batch of radiance queries with its expected answers. */
typedef enum { VERTEX, SURFACE, HIT, RAY } kind;
typedef struct {
    kind kind;
    uint32_t n, flags;
    uint32_t *index; /* vertex or triangle */
    float *a, *b;    /* dir | weights+dir | viewer+weights | origin+dir */
    float *rgb;
    uint8_t *source;
} batch;

static batch read_batch(reader *r, kind k) {
    batch b = {0};
    b.kind = k;
    b.n = u32(r);
    if (k == HIT || k == RAY) b.flags = u32(r);
    if (k == HIT) b.a = array(r, 3 * b.n, 4);
    if (k != RAY) b.index = array(r, b.n, 4);
    if (k != HIT && k != RAY) b.a = array(r, 3 * b.n, 4);
    if (k == RAY) b.a = array(r, 3 * b.n, 4);
    if (k != VERTEX) b.b = array(r, 3 * b.n, 4);
    b.rgb = array(r, 3 * b.n, 4);
    b.source = array(r, b.n, 1);
    return b;
}

static void free_batch(batch *b) {
    free(b->index);
    free(b->a);
    free(b->b);
    free(b->rgb);
    free(b->source);
}

/* Runs `b` batched into rgb/src; returns the status. */
static sslf_status run_batch(const sslf_file *f, const batch *b, float *rgb, uint8_t *src) {
    switch (b->kind) {
    case VERTEX: return sslf_vertex_radiance_batch(f, b->n, b->index, b->a, rgb, src);
    case SURFACE: return sslf_surface_radiance_batch(f, b->n, b->index, b->a, b->b, rgb, src);
    case HIT: return sslf_hit_radiance_batch(f, b->n, b->a, b->index, b->b, b->flags, rgb, src);
    default: return sslf_ray_radiance_batch(f, b->n, b->a, b->b, b->flags, rgb, src);
    }
}

/* Query i of `b` alone. */
static sslf_status run_one(const sslf_file *f, const batch *b, uint32_t i, float *rgb, uint8_t *src) {
    const float *a = b->a + 3 * i, *bb = b->b ? b->b + 3 * i : NULL;
    switch (b->kind) {
    case VERTEX: return sslf_vertex_radiance(f, b->index[i], a, rgb, src);
    case SURFACE: return sslf_surface_radiance(f, b->index[i], a, bb, rgb, src);
    case HIT: return sslf_hit_radiance(f, a, b->index[i], bb, b->flags, rgb, src);
    default: return sslf_ray_radiance(f, a, bb, b->flags, rgb, src);
    }
}

static const char *NAMES[] = {"vertex", "surface", "hit", "ray"};

/* Batched answers of `b` equal the expected ones to the bit; returns 1 if so. */
static int batch_matches(const sslf_file *f, const batch *b) {
    float *rgb = malloc(12 * b->n + 4);
    uint8_t *src = malloc(b->n + 1);
    sslf_status s = run_batch(f, b, rgb, src);
    int ok = s == SSLF_OK && memcmp(rgb, b->rgb, 12 * b->n) == 0 && memcmp(src, b->source, b->n) == 0;
    free(rgb);
    free(src);
    return ok;
}

static void check_batch(const sslf_file *f, const batch *b) {
    CHECK(batch_matches(f, b), "%s batch (flags %u) differs from the Rust reader", NAMES[b->kind], b->flags);
    /* Without the optional source array. */
    float *rgb = malloc(12 * b->n + 4);
    CHECK(run_batch(f, b, rgb, NULL) == SSLF_OK && memcmp(rgb, b->rgb, 12 * b->n) == 0,
          "%s batch without source", NAMES[b->kind]);
    free(rgb);
    for (uint32_t i = 0; i < b->n; i += stride) {
        float one[3];
        uint8_t src = 0xEE;
        sslf_status s = run_one(f, b, i, one, &src);
        CHECK(s == SSLF_OK && memcmp(one, b->rgb + 3 * i, 12) == 0 && src == b->source[i],
              "%s query %u alone: status %d, (%g %g %g) source %u, expected (%g %g %g) source %u",
              NAMES[b->kind], i, s, one[0], one[1], one[2], src, b->rgb[3 * i], b->rgb[3 * i + 1],
              b->rgb[3 * i + 2], b->source[i]);
    }
}

/* Nearest-probe queries with their expected answers. */
typedef struct {
    uint32_t n, k;
    float d;
    float *points, *dist;
    uint32_t *probes, *counts;
} knn;

static void check_knn(const sslf_file *f, reader *r) {
    knn q;
    q.n = u32(r);
    q.k = u32(r);
    q.d = f32(r);
    q.points = array(r, 3 * q.n, 4);
    q.probes = array(r, q.n * q.k, 4);
    q.dist = array(r, q.n * q.k, 4);
    q.counts = array(r, q.n, 4);
    uint32_t *probes = malloc(4 * q.n * q.k), *counts = malloc(4 * q.n);
    float *dist = malloc(4 * q.n * q.k);
    sslf_status s = sslf_nearest_probes_batch(f, q.n, q.points, q.k, q.d, probes, dist, counts);
    CHECK(s == SSLF_OK && memcmp(probes, q.probes, 4 * q.n * q.k) == 0 &&
              memcmp(dist, q.dist, 4 * q.n * q.k) == 0 && memcmp(counts, q.counts, 4 * q.n) == 0,
          "nearest probes (k %u, d %g) differ from the Rust reader", q.k, q.d);
    s = sslf_nearest_probes_batch(f, q.n, q.points, q.k, q.d, probes, NULL, NULL);
    CHECK(s == SSLF_OK && memcmp(probes, q.probes, 4 * q.n * q.k) == 0, "nearest probes without optional arrays");
    for (uint32_t i = 0; i < q.n; i += stride) {
        uint32_t count = 0;
        s = sslf_nearest_probes(f, q.points + 3 * i, q.k, q.d, probes, dist, &count);
        CHECK(s == SSLF_OK && count == q.counts[i] && memcmp(probes, q.probes + i * q.k, 4 * q.k) == 0 &&
                  memcmp(dist, q.dist + i * q.k, 4 * q.k) == 0,
              "nearest probes of point %u alone", i);
    }
    CHECK(sslf_nearest_probes(f, q.points, q.k, NAN, probes, dist, NULL) == SSLF_ERR_ARGUMENT, "NaN distance");
    free(probes);
    free(counts);
    free(dist);
    free(q.points);
    free(q.probes);
    free(q.dist);
    free(q.counts);
}

/* Threads sharing one handle, each running every batch several times. */
typedef struct {
    const sslf_file *f;
    const batch *batches;
    int count, ok;
} job;

static void *worker(void *arg) {
    job *j = arg;
    j->ok = 1;
    for (int round = 0; round < rounds; round++)
        for (int i = 0; i < j->count; i++) j->ok &= batch_matches(j->f, &j->batches[i]);
    return NULL;
}

static void check_errors(const sslf_file *f, const sslf_info *info) {
    float dir[3] = {0, 0, -1}, rgb[6];
    uint8_t src[2];
    sslf_file *none = (sslf_file *)1;
    CHECK(sslf_open(NULL, &none) == SSLF_ERR_NULL && none == NULL, "null path");
    CHECK(sslf_open("/nonexistent/room.sslf", &none) == SSLF_ERR_IO && none == NULL, "missing file");
    CHECK(strstr(sslf_last_error(), "nonexistent") != NULL, "the message names the file: %s", sslf_last_error());
    CHECK(sslf_get_info(NULL, NULL) == SSLF_ERR_NULL, "null file");
    CHECK(sslf_vertex_radiance(f, 0, NULL, rgb, src) == SSLF_ERR_NULL, "null dir");
    CHECK(sslf_vertex_radiance_batch(f, 0, NULL, NULL, NULL, NULL) == SSLF_OK, "an empty batch");
    CHECK(sslf_vertex_radiance_batch(f, (size_t)-1 / 2, (const uint32_t *)dir, dir, rgb, NULL) == SSLF_ERR_ARGUMENT,
          "a length that overflows");
    uint32_t v[2] = {0, 0};
    CHECK(sslf_vertex_radiance_batch(f, 2, v, rgb, rgb, NULL) == SSLF_ERR_ARGUMENT, "output overlapping input");
    CHECK(sslf_ray_radiance(f, dir, dir, 2, rgb, src) == SSLF_ERR_ARGUMENT, "unknown flags");
    sslf_probe p;
    CHECK(sslf_get_probe(f, (uint32_t)info->probe_count, &p) == SSLF_ERR_OUT_OF_RANGE, "probe past the end");
    float win[9];
    CHECK(sslf_get_probe_window(f, (uint32_t)info->probe_count, &win) == SSLF_ERR_OUT_OF_RANGE,
          "window past the end");
    CHECK(sslf_get_probe_window(f, 0, NULL) == SSLF_ERR_NULL, "null window");
    CHECK(sslf_probe_image(f, 0, rgb, 6) == SSLF_ERR_BUFFER_TOO_SMALL, "a small image buffer");
    CHECK(strlen(sslf_last_error()) > 0, "a message");
}

static void check_bad_files(const char *truncated, const char *damaged) {
    sslf_file *f = (sslf_file *)1;
    sslf_status s = sslf_open(truncated, &f);
    CHECK(s == SSLF_ERR_FORMAT && f == NULL, "truncated file: status %d", s);
    s = sslf_open(damaged, &f);
    CHECK(s == SSLF_OK, "a file with one damaged probe image opens (its small sections hold)");
    if (s != SSLF_OK) return;
    sslf_info info;
    sslf_get_info(f, &info);
    float *img = malloc(4 * 3 * 32 * 16);
    uint32_t last = (uint32_t)info.probe_count - 1;
    CHECK(sslf_probe_image(f, 0, img, 3 * 32 * 16) == SSLF_OK, "an intact probe reads");
    CHECK(sslf_probe_image(f, last, img, 3 * 32 * 16) == SSLF_ERR_CHECKSUM, "the damaged probe fails its checksum");
    float viewer[3] = {0.5f, 0.5f, 0.5f}, w[3] = {0.3f, 0.3f, 0.4f}, rgb[3];
    s = sslf_hit_radiance(f, viewer, 0, w, 0, rgb, NULL);
    CHECK(s == SSLF_ERR_UNREADABLE, "a query that needs the damaged probe: status %d", s);
    CHECK(strstr(sslf_last_error(), "probe") != NULL, "the message names the probe: %s", sslf_last_error());
    free(img);
    sslf_close(f);
}

static unsigned char *slurp(const char *path, size_t *len) {
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        perror(path);
        exit(2);
    }
    fseek(fp, 0, SEEK_END);
    *len = (size_t)ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char *d = malloc(*len + 1);
    if (fread(d, 1, *len, fp) != *len) exit(2);
    fclose(fp);
    return d;
}

int main(int argc, char **argv) {
    if (argc != 5 && !(argc == 6 && strcmp(argv[5], "quick") == 0)) {
        fprintf(stderr, "usage: sslf_test ROOM.sslf EXPECTED.bin TRUNCATED.sslf DAMAGED.sslf [quick]\n");
        return 2;
    }
    if (argc == 6) {
        stride = 8;
        rounds = 1;
    }
    CHECK(sslf_abi_version() == SSLF_ABI_VERSION, "library ABI %#x, header %#x", sslf_abi_version(),
          SSLF_ABI_VERSION);
    reader r = {0};
    r.data = slurp(argv[2], &r.len);
    CHECK(memcmp(take(&r, 8), "SSLFQ1\0\0", 8) == 0, "expected file magic");

    sslf_file *f = NULL;
    sslf_status s = sslf_open(argv[1], &f);
    if (s != SSLF_OK) {
        fprintf(stderr, "open %s: %d %s\n", argv[1], s, sslf_last_error());
        return 1;
    }
    /* The mesh, straight from the mapping. */
    uint32_t nv = u32(&r), nt = u32(&r);
    float *pos = array(&r, 3 * nv, 4), *nrm = array(&r, 3 * nv, 4);
    uint32_t *tri = array(&r, 3 * nt, 4);
    uint8_t *flags = array(&r, nt, 1);
    sslf_mesh m;
    CHECK(sslf_get_mesh(f, &m) == SSLF_OK, "mesh");
    CHECK(m.vertex_count == nv && m.triangle_count == nt, "mesh counts");
    CHECK(memcmp(m.positions, pos, 12 * nv) == 0 && memcmp(m.normals, nrm, 12 * nv) == 0 &&
              memcmp(m.triangles, tri, 12 * nt) == 0 && memcmp(m.triangle_flags, flags, nt) == 0,
          "mesh arrays");
    CHECK(m.in_mapping == (SSLF_MAPPED_POSITIONS | SSLF_MAPPED_NORMALS | SSLF_MAPPED_TRIANGLES |
                           SSLF_MAPPED_TRIANGLE_FLAGS),
          "every mesh array in the mapping (%u)", m.in_mapping);
    free(pos);
    free(nrm);
    free(tri);
    free(flags);

    sslf_info info;
    CHECK(sslf_get_info(f, &info) == SSLF_OK, "info");
    uint32_t k = u32(&r), lights = u32(&r), tables = u32(&r), probes = u32(&r);
    float d = f32(&r);
    CHECK(info.format_major == SSLF_ABI_VERSION_MAJOR && info.format_minor == SSLF_ABI_VERSION_MINOR,
          "format version");
    CHECK(info.vertex_count == nv && info.triangle_count == nt && info.light_triangle_count == lights &&
              info.table_count == tables && info.probe_count == probes,
          "info counts");
    CHECK(info.k == k && info.max_distance == d, "the container's k and d (%u, %g)", info.k, info.max_distance);

    batch batches[6];
    batches[0] = read_batch(&r, VERTEX);
    batches[1] = read_batch(&r, SURFACE);
    batches[2] = read_batch(&r, HIT);
    batches[3] = read_batch(&r, HIT);
    batches[4] = read_batch(&r, RAY);
    batches[5] = read_batch(&r, RAY);
    for (int i = 0; i < 6; i++) check_batch(f, &batches[i]);
    check_knn(f, &r);
    check_knn(f, &r);

    uint32_t two_plane = 0;
    for (uint32_t i = 0; i < probes; i++) {
        sslf_probe p;
        CHECK(sslf_get_probe(f, i, &p) == SSLF_OK, "probe %u", i);
        float pos3[3], rot[9];
        for (int c = 0; c < 3; c++) pos3[c] = f32(&r);
        for (int c = 0; c < 9; c++) rot[c] = f32(&r);
        uint32_t proj = u32(&r), w = u32(&r), h = u32(&r);
        float cone = f32(&r);
        CHECK(memcmp(p.position, pos3, 12) == 0 && memcmp(p.rotation, rot, 36) == 0 && p.projection == proj &&
                  p.width == w && p.height == h && p.missing_cone == cone,
              "probe %u record", i);
        float win[9], want_win[9];
        for (int c = 0; c < 9; c++) want_win[c] = f32(&r);
        CHECK(sslf_get_probe_window(f, i, &win) == SSLF_OK && memcmp(win, want_win, 36) == 0, "probe %u window", i);
        if (proj == 5) two_plane++;
        float *want = array(&r, 3 * (size_t)w * h, 4);
        float *img = malloc(12 * (size_t)w * h);
        CHECK(sslf_probe_image(f, i, img, 3 * (size_t)w * h) == SSLF_OK && memcmp(img, want, 12 * (size_t)w * h) == 0,
              "probe %u image", i);
        free(want);
        free(img);
    }
    CHECK(two_plane == 1, "one two-plane probe (%u)", two_plane);
    CHECK(r.at == r.len, "the whole expected file was read");

    /* Four threads on one handle. */
    pthread_t th[4];
    job jobs[4];
    for (int i = 0; i < 4; i++) {
        jobs[i] = (job){f, batches, 6, 0};
        pthread_create(&th[i], NULL, worker, &jobs[i]);
    }
    for (int i = 0; i < 4; i++) {
        pthread_join(th[i], NULL);
        CHECK(jobs[i].ok, "thread %d's answers", i);
    }

    check_errors(f, &info);
    for (int i = 0; i < 6; i++) free_batch(&batches[i]);
    sslf_close(f);
    sslf_close(NULL);
    check_bad_files(argv[3], argv[4]);
    free(r.data);

    if (failures) {
        fprintf(stderr, "sslf_test: %d checks failed\n", failures);
        return 1;
    }
    printf("sslf_test: all checks passed\n");
    return 0;
}
