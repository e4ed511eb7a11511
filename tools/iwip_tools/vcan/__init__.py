"""tools/vcan as a Python package: a real SocketCAN vcan0 (and vcan1...) for a command,
natively when the kernel has CAN, else in a throwaway QEMU guest booting Debian's kernel.

Standard library only: the Makefile and CI call tools/vcan before (and without) the
package install.  tools/vcan is the launcher; docs/vcan.md explains the design."""
