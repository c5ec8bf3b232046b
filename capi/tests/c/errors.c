/*
 * Every error path of the API from C: each bad call must return its status and leave a
 * message naming the argument, and nothing may crash.
 *
 *   errors ASSET TRUNCATED_ASSET FOREIGN_FILE [slow]
 *
 * "slow" adds the stalled-generator case (16 M draws; left out under valgrind).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plume.h"

static int g_failures = 0, g_checks = 0;

static void expect(PlumeStatus got, PlumeStatus want, const char *needle, const char *what) {
    ++g_checks;
    const char *msg = plume_last_error();
    if (got != want || (needle && !strstr(msg, needle))) {
        fprintf(stderr, "errors: %s: status %d (want %d), message \"%s\" (want \"%s\")\n", what, (int)got,
                (int)want, msg, needle ? needle : "");
        ++g_failures;
    }
}

#define EXPECT(call, want, needle) expect((call), (want), (needle), #call)

/* Every other number NaN or out of [0, 1): plume clamps them and still finishes. */
static float bad_random(void *user) {
    unsigned *n = (unsigned *)user;
    ++*n;
    if (*n % 2) return (*n % 4 == 1) ? NAN : 7.0f;
    return (float)((*n * 2654435761u) >> 8) / 16777216.0f;
}

/* A constant 0 stalls every exponential step: plume must give up with an error. */
static float zero_random(void *user) {
    (void)user;
    return 0.0f;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s ASSET TRUNCATED FOREIGN\n", argv[0]);
        return 2;
    }
    PlumeVolume *v = NULL, *none = (PlumeVolume *)1;
    /* Opening. */
    EXPECT(plume_volume_open(NULL, &v), PLUME_STATUS_NULL_ARGUMENT, "path");
    EXPECT(plume_volume_open(argv[1], NULL), PLUME_STATUS_NULL_ARGUMENT, "out_volume");
    EXPECT(plume_volume_open("/nonexistent/fire.plume", &none), PLUME_STATUS_IO, "/nonexistent/fire.plume");
    if (none != NULL) { fprintf(stderr, "errors: a failed open must set *out_volume to NULL\n"); ++g_failures; }
    EXPECT(plume_volume_open(argv[2], &v), PLUME_STATUS_IO, "truncated");
    EXPECT(plume_volume_open(argv[3], &v), PLUME_STATUS_IO, "magic");
#ifndef PLUME_TEST_VDB
    EXPECT(plume_volume_open_vdb(argv[3], NULL, PLUME_FILTER_TRILINEAR, 1, &v), PLUME_STATUS_UNSUPPORTED, "vdb");
#endif
    EXPECT(plume_volume_open_vdb(argv[3], NULL, 9, 1, &v), PLUME_STATUS_INVALID_ARGUMENT, "filter");
    EXPECT(plume_volume_open_vdb(argv[3], NULL, 0, 3, &v), PLUME_STATUS_INVALID_ARGUMENT, "cell_centered");
    EXPECT(plume_volume_open(argv[1], &v), PLUME_STATUS_OK, NULL);

    /* Handles. */
    PlumeVolumeInfo info;
    EXPECT(plume_volume_info(NULL, &info), PLUME_STATUS_NULL_ARGUMENT, "volume");
    EXPECT(plume_volume_info(v, NULL), PLUME_STATUS_NULL_ARGUMENT, "out_info");
    EXPECT(plume_volume_info(v, &info), PLUME_STATUS_OK, NULL);
    static uint64_t junk[8] = {0x1234, 5, 6, 7};
    EXPECT(plume_volume_info((const PlumeVolume *)junk, &info), PLUME_STATUS_INVALID_HANDLE, "not a plume volume");
    /* Fitting the kd-tree: bad rates by name; the asset stores its tree, so a good fit is
     * refused too. */
    EXPECT(plume_volume_fit_kdtree(NULL, 1.0f, 1.0f), PLUME_STATUS_NULL_ARGUMENT, "volume");
    EXPECT(plume_volume_fit_kdtree(v, NAN, 1.0f), PLUME_STATUS_INVALID_ARGUMENT, "density_rate");
    EXPECT(plume_volume_fit_kdtree(v, 1.0f, -1.0f), PLUME_STATUS_INVALID_ARGUMENT, "flame_rate");
    EXPECT(plume_volume_fit_kdtree(v, 0.0f, 0.0f), PLUME_STATUS_INVALID_ARGUMENT, "both 0");
    EXPECT(plume_volume_fit_kdtree(v, 10.0f, 0.0f), PLUME_STATUS_INVALID_ARGUMENT, "already built");
    PlumeSampler *s = NULL;
    EXPECT(plume_sampler_create(v, 7, PLUME_FILTER_NEAREST, &s), PLUME_STATUS_INVALID_ARGUMENT, "channel");
    EXPECT(plume_sampler_create(v, PLUME_CHANNEL_DENSITY, 5, &s), PLUME_STATUS_INVALID_ARGUMENT, "filter");
    EXPECT(plume_sampler_create(v, PLUME_CHANNEL_VELOCITY, 0, &s), PLUME_STATUS_INVALID_ARGUMENT, "no velocity");
    EXPECT(plume_sampler_create(v, PLUME_CHANNEL_DENSITY, PLUME_FILTER_TRILINEAR, &s), PLUME_STATUS_OK, NULL);
    /* A sampler is not a volume. */
    EXPECT(plume_volume_info((const PlumeVolume *)s, &info), PLUME_STATUS_INVALID_HANDLE, "not a plume volume");
    PlumeChannelInfo ci;
    EXPECT(plume_volume_channel_info(v, PLUME_CHANNEL_VELOCITY, &ci), PLUME_STATUS_INVALID_ARGUMENT, "velocity");
    EXPECT(plume_volume_channel_info(v, PLUME_CHANNEL_DENSITY, &ci), PLUME_STATUS_OK, NULL);

    /* Sampling. */
    float p[3] = {0.0f, 0.0f, 0.5f}, nanp[3] = {0.0f, NAN, 0.0f}, val[4];
    EXPECT(plume_sampler_sample(s, &p, 0.0f, val, 0), PLUME_STATUS_WRONG_SIZE, "out_count");
    EXPECT(plume_sampler_sample(s, &nanp, 0.0f, val, 1), PLUME_STATUS_INVALID_ARGUMENT, "point");
    EXPECT(plume_sampler_sample(s, &p, INFINITY, val, 1), PLUME_STATUS_INVALID_ARGUMENT, "time");
    EXPECT(plume_sampler_sample(s, NULL, 0.0f, val, 1), PLUME_STATUS_NULL_ARGUMENT, "point");
    EXPECT(plume_sampler_sample(s, &p, 0.0f, NULL, 1), PLUME_STATUS_NULL_ARGUMENT, "out_values");
    float pts[6] = {0, 0, 0, 0, 0, NAN};
    EXPECT(plume_sampler_sample_n(s, 2, pts, NULL, val, 1), PLUME_STATUS_WRONG_SIZE, "out_count");
    EXPECT(plume_sampler_sample_n(s, 2, pts, NULL, val, 2), PLUME_STATUS_INVALID_ARGUMENT, "point 1");
    EXPECT(plume_sampler_sample_n(s, 2, NULL, NULL, val, 2), PLUME_STATUS_NULL_ARGUMENT, "points");
    float lo[3] = {1, 1, 1}, hi[3] = {0, 0, 0};
    EXPECT(plume_sampler_range(s, &lo, &hi, &val[0], &val[1], 1), PLUME_STATUS_INVALID_ARGUMENT, "box_min");

    /* Rays, iterators, trackers. */
    PlumeMix mix = {1.0f, 0.0f}, bad_mix = {-1.0f, 0.0f};
    /* Through the middle of the volume, along +y. */
    PlumeRay ray = {{0.5f * (info.world_min[0] + info.world_max[0]), info.world_min[1] - 1.0f,
                     0.3f * info.world_min[2] + 0.7f * info.world_max[2]},
                    {0.0f, 1.0f, 0.0f}, 0.0f, INFINITY, 0.0f};
    PlumeRay nan_ray = ray, zero_dir = ray, bad_range = ray;
    nan_ray.origin[0] = NAN;
    memset(zero_dir.dir, 0, sizeof zero_dir.dir);
    bad_range.t_min = 2.0f;
    bad_range.t_max = 1.0f;
    PlumeIntervalIterator it;
    PlumeInterval iv;
    uint32_t found;
    EXPECT(plume_intervals_begin(v, 0, &mix, &ray, &it, sizeof it - 1000), PLUME_STATUS_WRONG_SIZE, "iterator_size");
    EXPECT(plume_intervals_next(&it, &iv, &found), PLUME_STATUS_INVALID_HANDLE, "iterator");
    EXPECT(plume_intervals_begin(v, 3, &mix, &ray, &it, sizeof it), PLUME_STATUS_INVALID_ARGUMENT, "structure");
    EXPECT(plume_intervals_begin(v, 0, &mix, &nan_ray, &it, sizeof it), PLUME_STATUS_INVALID_ARGUMENT, "ray");
    EXPECT(plume_intervals_begin(v, 0, &mix, &zero_dir, &it, sizeof it), PLUME_STATUS_INVALID_ARGUMENT, "dir is zero");
    EXPECT(plume_intervals_begin(v, 0, &mix, &bad_range, &it, sizeof it), PLUME_STATUS_INVALID_ARGUMENT, "t range");
    EXPECT(plume_intervals_begin(v, 0, &bad_mix, &ray, &it, sizeof it), PLUME_STATUS_INVALID_ARGUMENT, "mix");
    EXPECT(plume_intervals_begin(v, 2, &mix, &ray, &it, sizeof it), PLUME_STATUS_OK, NULL);
    EXPECT(plume_intervals_next(&it, NULL, &found), PLUME_STATUS_NULL_ARGUMENT, "out_interval");
    PlumeInterval few[1];
    size_t count;
    EXPECT(plume_intervals_collect(v, 0, &mix, &ray, few, 0, &count), PLUME_STATUS_WRONG_SIZE, "capacity");

    PlumeMedium medium = {20.0f, {1.0f, 0.0f}}, neg = {-1.0f, {1.0f, 0.0f}};
    PlumeRandom rng;
    PlumeFlight f;
    PlumeEstimate e;
    EXPECT(plume_random_seed(NULL, 1, 2), PLUME_STATUS_NULL_ARGUMENT, "random");
    EXPECT(plume_random_seed(&rng, 1, 2), PLUME_STATUS_OK, NULL);
    EXPECT(plume_free_flight(v, 2, 5, &medium, &ray, &rng, &f), PLUME_STATUS_INVALID_ARGUMENT, "tracker");
    EXPECT(plume_free_flight(v, 2, 0, &neg, &ray, &rng, &f), PLUME_STATUS_INVALID_ARGUMENT, "sigma_t");
    /* Over 10^5 collisions a voxel at the fire's peak (2.3e5): refused. Not much over, so
       that without the check the calls return (in a fraction of a second) and fail here,
       rather than never return. */
    PlumeMedium opaque = {2.5e7f, {1.0f, 0.0f}};
    EXPECT(plume_free_flight(v, 2, 0, &opaque, &ray, &rng, &f), PLUME_STATUS_INVALID_ARGUMENT,
           "collisions a voxel at the volume's peak");
    EXPECT(plume_transmittance(v, 2, 0, &opaque, &ray, &rng, &e), PLUME_STATUS_INVALID_ARGUMENT, "medium->sigma_t");
    EXPECT(plume_free_flight(v, 2, 0, &medium, &ray, NULL, &f), PLUME_STATUS_NULL_ARGUMENT, "random");
    EXPECT(plume_transmittance(v, 2, 9, &medium, &ray, &rng, &e), PLUME_STATUS_INVALID_ARGUMENT, "estimator");
    EXPECT(plume_transmittance(v, 2, 0, &medium, &nan_ray, &rng, &e), PLUME_STATUS_INVALID_ARGUMENT, "ray");
    /* Hero-wavelength MIS: the scales and their outputs. */
    float scales[3] = {1.0f, 0.5f, 2.0f}, bad_scales[3] = {1.0f, 0.0f, 2.0f}, ratios[3], product;
    EXPECT(plume_free_flight_spectral(v, 2, 0, &medium, &ray, &rng, NULL, 3, &f, ratios), PLUME_STATUS_NULL_ARGUMENT,
           "scales");
    EXPECT(plume_free_flight_spectral(v, 2, 0, &medium, &ray, &rng, scales, 3, &f, NULL), PLUME_STATUS_NULL_ARGUMENT,
           "out_ratios");
    EXPECT(plume_free_flight_spectral(v, 2, 0, &medium, &ray, &rng, scales, 0, &f, ratios),
           PLUME_STATUS_INVALID_ARGUMENT, "count");
    EXPECT(plume_free_flight_spectral(v, 2, 0, &medium, &ray, &rng, bad_scales, 3, &f, ratios),
           PLUME_STATUS_INVALID_ARGUMENT, "scales[1]");
    EXPECT(plume_free_flight_spectral(v, 2, 7, &medium, &ray, &rng, scales, 3, &f, ratios),
           PLUME_STATUS_INVALID_ARGUMENT, "tracker");
    EXPECT(plume_transmittance_spectral(v, 2, &medium, &ray, &rng, scales, 3, NULL, ratios),
           PLUME_STATUS_NULL_ARGUMENT, "out_product");
    EXPECT(plume_transmittance_spectral(v, 2, &medium, &nan_ray, &rng, scales, 3, &product, ratios),
           PLUME_STATUS_INVALID_ARGUMENT, "ray");
    EXPECT(plume_free_flight_spectral(v, 2, 0, &medium, &ray, &rng, scales, 3, &f, ratios), PLUME_STATUS_OK, NULL);
    EXPECT(plume_transmittance_spectral(v, 2, &medium, &ray, &rng, scales, 3, &product, ratios), PLUME_STATUS_OK,
           NULL);
    if (!(product >= 0.0f && product <= 1.0f) || !(ratios[0] > 0.0f && ratios[0] <= 1.0f)) {
        fprintf(stderr, "errors: spectral transmittance %g, ratio %g\n", product, ratios[0]);
        ++g_failures;
    }
    unsigned draws = 0;
    PlumeRandom host = {bad_random, &draws, 0, 0};
    EXPECT(plume_transmittance(v, 2, 0, &medium, &ray, &host, &e), PLUME_STATUS_OK, NULL);
    if (!(e.value >= 0.0f && e.value <= 1.0f) || draws == 0) {
        fprintf(stderr, "errors: NaN random numbers gave %g after %u draws\n", e.value, draws);
        ++g_failures;
    }
    if (argc > 4 && strcmp(argv[4], "slow") == 0) {
        PlumeRandom stuck = {zero_random, NULL, 0, 0};
        EXPECT(plume_free_flight(v, 2, 0, &medium, &ray, &stuck, &f), PLUME_STATUS_INVALID_ARGUMENT, "degenerate");
    }

    /* Emission. */
    PlumeEmission em = {0, 0, 1500.0f, 3000.0f, 0.0f, 1.0f, 0.01f, 1.0f, 3000.0f, {1.0f, 0.0f}};
    PlumeEmission bad_em = em;
    bad_em.weight = 4;
    float nm[2] = {500.0f, -1.0f}, rad[2];
    EXPECT(plume_emission(v, &bad_em, &p, 0.0f, 1, nm, NULL, rad), PLUME_STATUS_INVALID_ARGUMENT, "weight");
    EXPECT(plume_emission(v, &em, &p, 0.0f, 2, nm, NULL, rad), PLUME_STATUS_INVALID_ARGUMENT, "wavelengths_nm[1]");
    em.weight = 1;
    EXPECT(plume_emission(v, &em, &p, 0.0f, 1, nm, NULL, rad), PLUME_STATUS_NULL_ARGUMENT, "sigma_a");

    /* Release, then every use of the released handles is an error, not a crash. */
    EXPECT(plume_sampler_release(s), PLUME_STATUS_OK, NULL);
    EXPECT(plume_sampler_sample(s, &p, 0.0f, val, 1), PLUME_STATUS_INVALID_HANDLE, "released");
    EXPECT(plume_volume_retain(v), PLUME_STATUS_OK, NULL);
    EXPECT(plume_volume_release(v), PLUME_STATUS_OK, NULL);
    EXPECT(plume_volume_info(v, &info), PLUME_STATUS_OK, NULL);
    EXPECT(plume_volume_release(v), PLUME_STATUS_OK, NULL);
    EXPECT(plume_volume_info(v, &info), PLUME_STATUS_INVALID_HANDLE, "released");
    EXPECT(plume_volume_release(v), PLUME_STATUS_INVALID_HANDLE, "released");
    EXPECT(plume_transmittance(v, 2, 0, &medium, &ray, &rng, &e), PLUME_STATUS_INVALID_HANDLE, "released");
    EXPECT(plume_volume_release(NULL), PLUME_STATUS_NULL_ARGUMENT, "volume");

    if (g_failures) {
        fprintf(stderr, "errors: %d of %d checks failed\n", g_failures, g_checks);
        return 1;
    }
    printf("errors: %d error paths checked\n", g_checks);
    return 0;
}
