/* fw_host.c - host build of the QEMU firmware image's periods
 * (firmware/port/cortex-m/fw_stub.c with the same law and calibration), to
 * compare its report with the target's line by line (tests/pil/run_fw.sh).
 * usage: fw_host [PERIODS]   (default 600, as FW_PERIODS in fw_main.c) */
#include <stdio.h>
#include <stdlib.h>

#include "../../firmware/port/cortex-m/board.h"
#include "../../firmware/port/cortex-m/fw_stub.h"

int main(int argc, char **argv)
{
    const unsigned long n = argc > 1 ? strtoul(argv[1], NULL, 10) : 600ul;
    static fw_stub_t fw;
    law_t law;
    if (fw_law_bind(&law) != 0 || fw_stub_init(&fw, &law) != 0) {
        fprintf(stderr, "fw_host: configuration rejected\n");
        return 1;
    }
    for (unsigned long i = 0; i < n; i++) {
        fw_stub_period(&fw);
    }
    /* in hex, as the target image prints them (fw_main.c) */
    printf("periods %08lx\ncommands %08x\nbad_commands %08x\nstate %08x\napp_steps %08x\n"
           "crc %08x\n", n, (unsigned)fw.commands, (unsigned)fw.bad_commands, (unsigned)fw.app.state,
           (unsigned)fw.app.n.steps, (unsigned)fw.crc);
    return 0;
}
