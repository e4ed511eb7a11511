/* gen_seeds.c - the seed corpus of the frames target (tests/fuzz/corpus/frames).
 *
 *   gen_seeds DIR     writes one file per seed into DIR (make fuzz-seeds)
 *
 * Seeds are programs in the byte format of fuzz_frames.c: every DBC id with
 * a valid frame of its DBC length (E2E-protected where the DBC says so), as a
 * raw frame to app_rx and through the port; and a few sessions that walk the
 * state machine: INIT -> WARMUP -> RUN, encoder silence -> FAULT, reset ->
 * INIT, lost / repeated / corrupted E2E frames. Deterministic output. */
#include <stdio.h>
#include <string.h>

#include "../../firmware/protocol/e2e.h"
#include "../../firmware/protocol/gen/iwip.h"

#define N_IDS 20u
static const struct {
    uint32_t id;
    const char *name;
} k_ids[N_IDS] = {
    {IWIP_SYNC_FRAME_ID, "sync"},
    {IWIP_FW_EMCY_FRAME_ID, "fw_emcy"},
    {IWIP_SIM_ENCODER_FRAME_ID, "sim_encoder"},
    {IWIP_SIM_MOTOR_STATUS_FRAME_ID, "sim_motor_status"},
    {IWIP_FW_MOTOR_CMD_FRAME_ID, "fw_motor_cmd"},
    {IWIP_TOOL_DISTURBANCE_FRAME_ID, "tool_disturbance"},
    {IWIP_TOOL_SIM_CONTROL_FRAME_ID, "tool_sim_control"},
    {IWIP_TOOL_FW_CONTROL_FRAME_ID, "tool_fw_control"},
    {IWIP_FW_TLM_REF_FRAME_ID, "fw_tlm_ref"},
    {IWIP_FW_TLM_Z01_FRAME_ID, "fw_tlm_z01"},
    {IWIP_FW_TLM_Z2_U_FRAME_ID, "fw_tlm_z2_u"},
    {IWIP_FW_TLM_SIGMA_FRAME_ID, "fw_tlm_sigma"},
    {IWIP_FW_TLM_SIGMA2_FRAME_ID, "fw_tlm_sigma2"},
    {IWIP_FW_TLM_STATE_FRAME_ID, "fw_tlm_state"},
    {IWIP_SIM_TRUTH_FRAME_ID, "sim_truth"},
    {IWIP_SIM_TRUTH2_FRAME_ID, "sim_truth2"},
    {IWIP_FW_HEARTBEAT_FRAME_ID, "fw_heartbeat"},
    {IWIP_SIM_HEARTBEAT_FRAME_ID, "sim_heartbeat"},
    {IWIP_FW_CALIB_INFO_FRAME_ID, "fw_calib_info"},
    {IWIP_SIM_PLANT_INFO_FRAME_ID, "sim_plant_info"},
};

enum { OP_STEP = 0, OP_RAW = 2, OP_FIXCRC = 3, OP_ENC = 4, OP_MOT = 5, OP_PORT = 6, OP_CTL = 7 };

typedef struct {
    uint8_t b[4096];
    size_t n;
} prog_t;

static void put(prog_t *p, uint8_t v)
{
    if (p->n < sizeof p->b) {
        p->b[p->n++] = v;
    }
}

static void op(prog_t *p, unsigned kind, unsigned sel)
{
    put(p, (uint8_t)((kind << 5) | (sel & 0x1Fu)));
}

static void u32(prog_t *p, uint32_t v)
{
    for (unsigned k = 0u; k < 4u; k++) {
        put(p, (uint8_t)(v >> (8u * k)));
    }
}

static void raw(prog_t *p, unsigned kind, unsigned sel, uint8_t dlc, const uint8_t d[8])
{
    op(p, kind, sel);
    put(p, dlc);
    for (unsigned i = 0u; i < 8u; i++) {
        put(p, d[i]);
    }
}

/* a valid frame of DBC id number i with non-trivial signal values */
static uint8_t valid_frame(unsigned i, uint8_t d[8], uint8_t *alive)
{
    int len = -1;
    memset(d, 0, 8);
    switch (k_ids[i].id) {
    case IWIP_SYNC_FRAME_ID: { struct iwip_sync_t m = {42u}; len = iwip_sync_pack(d, &m, 8u); break; }
    case IWIP_FW_EMCY_FRAME_ID: { struct iwip_fw_emcy_t m = {0x8100u, 0x10u, 1u, 7u}; len = iwip_fw_emcy_pack(d, &m, 8u); break; }
    case IWIP_SIM_ENCODER_FRAME_ID: {
        struct iwip_sim_encoder_t m = {3490659, 1u, 1u, 0u, 0u};
        len = iwip_sim_encoder_pack(d, &m, 8u);
        e2e_protect(d, IWIP_SIM_ENCODER_FRAME_ID, alive);
        break;
    }
    case IWIP_SIM_MOTOR_STATUS_FRAME_ID: {
        struct iwip_sim_motor_status_t m;
        memset(&m, 0, sizeof m);
        m.wheel_speed = -12345;
        m.applied_torque = 1200;
        m.motor_status_bits = 1u;
        len = iwip_sim_motor_status_pack(d, &m, 8u);
        e2e_protect(d, IWIP_SIM_MOTOR_STATUS_FRAME_ID, alive);
        break;
    }
    case IWIP_FW_MOTOR_CMD_FRAME_ID: {
        struct iwip_fw_motor_cmd_t m;
        memset(&m, 0, sizeof m);
        m.torque_cmd = -2500000;
        m.cmd_mode = 1u;
        m.cmd_sync = 5u;
        len = iwip_fw_motor_cmd_pack(d, &m, 8u);
        e2e_protect(d, IWIP_FW_MOTOR_CMD_FRAME_ID, alive);
        break;
    }
    case IWIP_TOOL_DISTURBANCE_FRAME_ID: { struct iwip_tool_disturbance_t m; memset(&m, 0, sizeof m); m.dist_c1 = 500000; m.dist_apply_at = 100u; len = iwip_tool_disturbance_pack(d, &m, 8u); break; }
    case IWIP_TOOL_SIM_CONTROL_FRAME_ID: { struct iwip_tool_sim_control_t m; memset(&m, 0, sizeof m); len = iwip_tool_sim_control_pack(d, &m, 8u); break; }
    case IWIP_TOOL_FW_CONTROL_FRAME_ID: { struct iwip_tool_fw_control_t m = {1u}; len = iwip_tool_fw_control_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_REF_FRAME_ID: { struct iwip_fw_tlm_ref_t m = {8726646, -1000}; len = iwip_fw_tlm_ref_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_Z01_FRAME_ID: { struct iwip_fw_tlm_z01_t m = {3490659, 2000}; len = iwip_fw_tlm_z01_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_Z2_U_FRAME_ID: { struct iwip_fw_tlm_z2_u_t m = {-3000, 4000}; len = iwip_fw_tlm_z2_u_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_SIGMA_FRAME_ID: { struct iwip_fw_tlm_sigma_t m = {-100, 200}; len = iwip_fw_tlm_sigma_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_SIGMA2_FRAME_ID: { struct iwip_fw_tlm_sigma2_t m = {300, -400}; len = iwip_fw_tlm_sigma2_pack(d, &m, 8u); break; }
    case IWIP_FW_TLM_STATE_FRAME_ID: { struct iwip_fw_tlm_state_t m = {-16384, 2u, 9u, 0u}; len = iwip_fw_tlm_state_pack(d, &m, 8u); break; }
    case IWIP_SIM_TRUTH_FRAME_ID: { struct iwip_sim_truth_t m; memset(&m, 0, sizeof m); len = iwip_sim_truth_pack(d, &m, 8u); break; }
    case IWIP_SIM_TRUTH2_FRAME_ID: { struct iwip_sim_truth2_t m; memset(&m, 0, sizeof m); len = iwip_sim_truth2_pack(d, &m, 8u); break; }
    case IWIP_FW_CALIB_INFO_FRAME_ID: { struct iwip_fw_calib_info_t m; memset(&m, 0, sizeof m); m.calib_index = 1u; m.calib_mlg = 354900000000LL; len = iwip_fw_calib_info_pack(d, &m, 8u); break; }
    case IWIP_SIM_PLANT_INFO_FRAME_ID: { struct iwip_sim_plant_info_t m; memset(&m, 0, sizeof m); m.plant_index = 3u; m.plant_theta1_bias = -8726646259LL; len = iwip_sim_plant_info_pack(d, &m, 8u); break; }
    case IWIP_FW_HEARTBEAT_FRAME_ID: { struct iwip_fw_heartbeat_t m; memset(&m, 0, sizeof m); len = iwip_fw_heartbeat_pack(d, &m, 8u); break; }
    case IWIP_SIM_HEARTBEAT_FRAME_ID: { struct iwip_sim_heartbeat_t m; memset(&m, 0, sizeof m); len = iwip_sim_heartbeat_pack(d, &m, 8u); break; }
    default: break;
    }
    return (uint8_t)((len > 0) ? len : 0);
}

static int save(const char *dir, const char *name, const prog_t *p)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(p->b, 1u, p->n, f) != p->n) {
        perror(path);
        if (f != NULL) {
            fclose(f);
        }
        return 1;
    }
    return fclose(f) != 0;
}

/* one lockstep period as the simulator sends it: encoder, motor, SYNC, step */
static void period(prog_t *p, uint32_t theta, uint16_t k)
{
    op(p, OP_ENC, 1u);
    u32(p, theta);
    op(p, OP_MOT, 0u);
    for (unsigned i = 0u; i < 8u; i++) {
        put(p, (uint8_t)(i * 17u + k));
    }
    op(p, OP_CTL, 1u);
    put(p, (uint8_t)k);
    put(p, (uint8_t)(k >> 8));
    op(p, OP_STEP, 0u);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s DIR\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1];
    int bad = 0;
    char name[128];
    uint8_t d[8];
    for (unsigned i = 0u; i < N_IDS; i++) {
        prog_t p = {{0}, 0u};
        uint8_t alive = 0u;
        put(&p, 0x10u); /* enc_timeout 1, no c2_max, heartbeat 20 */
        const uint8_t len = valid_frame(i, d, &alive);
        raw(&p, OP_RAW, i, len, d);
        op(&p, OP_STEP, 0u);
        snprintf(name, sizeof name, "id-%03x-%s", (unsigned)k_ids[i].id, k_ids[i].name);
        bad |= save(dir, name, &p);
        /* the same through the loopback port and app_poll */
        p.n = 1u;
        raw(&p, OP_PORT, i, len, d);
        op(&p, OP_STEP, 0u);
        snprintf(name, sizeof name, "port-%03x-%s", (unsigned)k_ids[i].id, k_ids[i].name);
        bad |= save(dir, name, &p);
    }
    {
        /* unknown id (two id bytes follow sel >= 20), over-long DLC */
        prog_t p = {{0}, 0u};
        put(&p, 0x12u);
        op(&p, OP_RAW, 31u);
        put(&p, 0x55u);
        put(&p, 0x05u); /* id 0x555 */
        put(&p, 8u);
        for (unsigned i = 0u; i < 8u; i++) put(&p, (uint8_t)i);
        op(&p, OP_RAW, 2u); /* encoder, DLC 15 */
        put(&p, 15u);
        for (unsigned i = 0u; i < 8u; i++) put(&p, 0xFFu);
        op(&p, OP_STEP, 0u);
        bad |= save(dir, "unknown-id-and-dlc15", &p);
    }
    {
        /* INIT -> WARMUP -> RUN (c2_max on), then silence -> FAULT, reset -> INIT -> RUN */
        prog_t p = {{0}, 0u};
        put(&p, 0x16u); /* enc_timeout 3, c2_max 0.05, heartbeat 2 */
        op(&p, OP_STEP, 0u);
        for (uint16_t k = 1u; k < 40u; k++) period(&p, 3490659u, k);
        for (unsigned k = 0u; k < 5u; k++) op(&p, OP_STEP, 0u);
        op(&p, OP_CTL, 0u);
        put(&p, 1u); /* ResetFault */
        for (uint16_t k = 45u; k < 70u; k++) period(&p, (uint32_t)(-1745329), k);
        bad |= save(dir, "session-run-fault-reset", &p);
    }
    {
        /* E2E: repeated, lost, wrong sequence and corrupted encoder frames */
        prog_t p = {{0}, 0u};
        put(&p, 0x03u); /* enc_timeout 4 */
        uint8_t alive = 0u;
        for (unsigned k = 0u; k < 12u; k++) {
            struct iwip_sim_encoder_t m = {1000000, (uint16_t)k, 1u, 0u, 0u};
            memset(d, 0, sizeof d);
            (void)iwip_sim_encoder_pack(d, &m, 8u);
            if (k == 4u) alive = (uint8_t)(alive - 1u) & 0x0Fu;      /* repeated */
            if (k == 6u) alive = (uint8_t)(alive + 2u) & 0x0Fu;      /* lost two */
            if (k == 8u) alive = (uint8_t)(alive + 9u) & 0x0Fu;      /* wrong sequence */
            e2e_protect(d, IWIP_SIM_ENCODER_FRAME_ID, &alive);
            if (k == 10u) d[3] ^= 0x40u;                             /* bad CRC */
            raw(&p, OP_RAW, 2u, 8u, d);
            op(&p, OP_STEP, 0u);
        }
        bad |= save(dir, "e2e-encoder-sequence", &p);
    }
    {
        /* CRC fixed by the harness over fuzzed bytes; extreme angles */
        prog_t p = {{0}, 0u};
        put(&p, 0x05u);
        memset(d, 0xA5u, sizeof d);
        raw(&p, OP_FIXCRC, 2u, 8u, d);
        raw(&p, OP_FIXCRC, 3u, 8u, d);
        op(&p, OP_STEP, 0u);
        for (uint16_t k = 1u; k < 30u; k++) period(&p, (k & 1u) ? 0x7FFFFFFFu : 0x80000000u, k);
        bad |= save(dir, "extreme-angles", &p);
    }
    return bad ? 1 : 0;
}
