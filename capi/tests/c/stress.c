/*
 * Eight threads on shared handles: every query of the API, run by all threads at once on
 * one volume and one sampler, must give exactly what one thread computed first (the
 * random numbers are seeded per ray), while the threads also retain and release the
 * shared volume. Exit 0 when everything matches.
 *
 *   stress ASSET
 */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "plume.h"

#define THREADS 8
#define RAYS 256
#define POINTS 512
#define MAX_INTERVALS 4096

typedef struct {
    float transmittance[RAYS][3];
    float flight_t[RAYS][2];
    uint32_t flight_hit[RAYS][2];
    size_t intervals[RAYS][3];
    double interval_sum[RAYS][3];
    float samples[POINTS];
    float sample_one[POINTS];
    float range[2];
    float emission[4];
} Results;

static const PlumeVolume *g_volume;
static const PlumeSampler *g_sampler;
static PlumeVolumeInfo g_info;
static Results g_ref;
static Results g_out[THREADS];
static int g_fail[THREADS];

static PlumeRay ray_of(int r) {
    /* Rays from a ring around the volume through points inside it. */
    float c[3], e[3];
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5f * (g_info.world_min[a] + g_info.world_max[a]);
        e[a] = g_info.world_max[a] - g_info.world_min[a];
    }
    float ang = 0.37f * (float)r;
    float o[3] = {c[0] + e[0] * cosf(ang), c[1] + e[1] * sinf(ang), c[2] + e[2] * (0.3f * sinf(1.7f * (float)r))};
    float p[3] = {c[0] + 0.2f * e[0] * sinf(2.3f * (float)r), c[1] + 0.2f * e[1] * cosf(1.1f * (float)r),
                  c[2] + 0.4f * e[2] * sinf(0.9f * (float)r)};
    float d[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
    float n = sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    PlumeRay ray = {{o[0], o[1], o[2]}, {d[0] / n, d[1] / n, d[2] / n}, 0.0f, 1.0e30f, 0.0f};
    return ray;
}

#define CHECK(call)                                                                   \
    do {                                                                              \
        PlumeStatus s_ = (call);                                                      \
        if (s_ != PLUME_STATUS_OK) {                                                  \
            fprintf(stderr, "stress: %s failed: %s\n", #call, plume_last_error());   \
            return 1;                                                                 \
        }                                                                             \
    } while (0)

static int run(Results *out) {
    PlumeMedium medium = {20.0f, {1.0f, 0.0f}};
    PlumeMix mix = {1.0f, 0.0f};
    for (int r = 0; r < RAYS; ++r) {
        PlumeRay ray = ray_of(r);
        for (int e = 0; e < 3; ++e) {
            PlumeRandom rng;
            CHECK(plume_random_seed(&rng, 11, (uint64_t)r));
            PlumeEstimate est;
            CHECK(plume_transmittance(g_volume, PLUME_STRUCTURE_KDTREE, (uint32_t)e, &medium, &ray, &rng, &est));
            out->transmittance[r][e] = est.value;
        }
        for (int k = 0; k < 2; ++k) {
            PlumeRandom rng;
            CHECK(plume_random_seed(&rng, 13, (uint64_t)r));
            PlumeFlight f;
            CHECK(plume_free_flight(g_volume, PLUME_STRUCTURE_SUPERVOXEL, (uint32_t)k, &medium, &ray, &rng, &f));
            out->flight_t[r][k] = f.t;
            out->flight_hit[r][k] = f.collided;
        }
        for (int s = 0; s < 3; ++s) {
            PlumeIntervalIterator it;
            CHECK(plume_intervals_begin(g_volume, (uint32_t)s, &mix, &ray, &it, sizeof it));
            size_t n = 0;
            double sum = 0.0;
            for (;;) {
                PlumeInterval iv;
                uint32_t found = 0;
                CHECK(plume_intervals_next(&it, &iv, &found));
                if (!found) break;
                ++n;
                sum += (double)iv.majorant * (double)(iv.t1 - iv.t0);
            }
            out->intervals[r][s] = n;
            out->interval_sum[r][s] = sum;
        }
        if (r % 3 == 0) {
            CHECK(plume_volume_retain(g_volume));
            CHECK(plume_volume_release(g_volume));
        }
    }
    float pts[3 * POINTS];
    for (int p = 0; p < POINTS; ++p)
        for (int a = 0; a < 3; ++a)
            pts[3 * p + a] = g_info.world_min[a] + (g_info.world_max[a] - g_info.world_min[a]) *
                                                       (0.5f + 0.45f * sinf(0.7f * (float)(p * 3 + a)));
    CHECK(plume_sampler_sample_n(g_sampler, POINTS, pts, NULL, out->samples, POINTS));
    for (int p = 0; p < POINTS; ++p)
        CHECK(plume_sampler_sample(g_sampler, (const float(*)[3]) & pts[3 * p], 0.0f, &out->sample_one[p], 1));
    CHECK(plume_sampler_range(g_sampler, &g_info.world_min, &g_info.world_max, &out->range[0], &out->range[1], 1));
    PlumeEmission em = {0, 0, 1500.0f, 3000.0f, 0.0f, 1.0f, 0.01f, 1.0f, 3000.0f, {1.0f, 0.0f}};
    float nm[4] = {450.0f, 550.0f, 600.0f, 650.0f};
    float c[3];
    for (int a = 0; a < 3; ++a) c[a] = 0.5f * (g_info.world_min[a] + g_info.world_max[a]);
    c[2] = g_info.world_min[2] + 0.2f * (g_info.world_max[2] - g_info.world_min[2]);
    CHECK(plume_emission(g_volume, &em, (const float(*)[3])c, 0.0f, 4, nm, NULL, out->emission));
    return 0;
}

static void *worker(void *arg) {
    int t = (int)(size_t)arg;
    g_fail[t] = run(&g_out[t]);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s ASSET\n", argv[0]);
        return 2;
    }
    PlumeVolume *volume = NULL;
    PlumeSampler *sampler = NULL;
    if (plume_volume_open(argv[1], &volume) != PLUME_STATUS_OK ||
        plume_volume_info(volume, &g_info) != PLUME_STATUS_OK ||
        plume_sampler_create(volume, PLUME_CHANNEL_DENSITY, PLUME_FILTER_TRILINEAR, &sampler) != PLUME_STATUS_OK) {
        fprintf(stderr, "stress: %s\n", plume_last_error());
        return 1;
    }
    g_volume = volume;
    g_sampler = sampler;
    /* The sampler holds its own reference: the volume stays alive through it too. */
    if (run(&g_ref)) return 1;
    pthread_t ids[THREADS];
    for (int t = 0; t < THREADS; ++t) pthread_create(&ids[t], NULL, worker, (void *)(size_t)t);
    for (int t = 0; t < THREADS; ++t) pthread_join(ids[t], NULL);
    int bad = 0;
    for (int t = 0; t < THREADS; ++t) {
        if (g_fail[t] || memcmp(&g_out[t], &g_ref, sizeof g_ref) != 0) {
            fprintf(stderr, "stress: thread %d differs from the single-thread results\n", t);
            bad = 1;
        }
    }
    /* The single-thread reference must have met the medium at all. */
    int hits = 0, some_intervals = 0;
    float sample_diff = 0.0f;
    for (int r = 0; r < RAYS; ++r) {
        hits += (int)g_ref.flight_hit[r][0];
        some_intervals += g_ref.intervals[r][2] > 0;
    }
    for (int p = 0; p < POINTS; ++p) sample_diff += fabsf(g_ref.samples[p] - g_ref.sample_one[p]);
    if (hits == 0 || some_intervals == 0 || sample_diff != 0.0f || g_ref.range[1] <= 0.0f ||
        g_ref.emission[3] <= 0.0f) {
        fprintf(stderr, "stress: implausible reference (hits %d, rays with intervals %d, batch vs single %g, range max %g, emission %g)\n",
                hits, some_intervals, sample_diff, g_ref.range[1], g_ref.emission[3]);
        bad = 1;
    }
    plume_sampler_release(sampler);
    plume_volume_release(volume);
    if (!bad) printf("stress: %d threads x %d rays agree; %d of %d flights collided\n", THREADS, RAYS, hits, RAYS);
    return bad;
}
