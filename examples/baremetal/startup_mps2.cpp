// Minimal start-up for the Arm MPS2 AN386 board (Cortex-M4), as QEMU emulates it
// (`qemu-system-arm -M mps2-an386 -semihosting`): the vector table, the reset handler (copy
// .data, clear .bss, enable the FPU when built for it, run the static constructors, call
// camo_baremetal_run()), and a report of main.cpp's result globals through semihosting, which
// QEMU prints on the host; the exit status becomes QEMU's exit code. Linked with mps2_an386.ld.
// SPDX-License-Identifier: MIT
#include <cstdint>

extern "C" {
int camo_baremetal_run();
void __libc_init_array();
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, __stack_top;
extern volatile std::uint32_t g_status, g_hash_lo, g_hash_hi, g_heap_peak_bytes, g_figure_pixels;
extern char g_error[];
// newlib's __libc_init_array calls these (crti/crtn are not linked: -nostartfiles).
void _init() {}
void _fini() {}
}

namespace {

// Semihosting: r0 = operation, r1 = argument, `bkpt 0xab` (M profile).
int semihost(int op, const void* arg) {
    register int r0 __asm__("r0") = op;
    register const void* r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
void write0(const char* s) { semihost(0x04, s); }  // SYS_WRITE0: a NUL-terminated string
[[noreturn]] void exit_with(int code) {
    // SYS_EXIT_EXTENDED: {ADP_Stopped_ApplicationExit, code}; QEMU exits with `code`.
    const std::uint32_t block[2] = {0x20026u, static_cast<std::uint32_t>(code)};
    semihost(0x20, block);
    for (;;) {
    }
}
void write_hex(std::uint32_t v) {
    char buf[9];
    for (int i = 7; i >= 0; --i, v >>= 4) buf[i] = "0123456789abcdef"[v & 15u];
    buf[8] = 0;
    write0(buf);
}
void write_dec(std::uint32_t v) {
    char buf[11];
    int i = 10;
    buf[i] = 0;
    do {
        buf[--i] = static_cast<char>('0' + v % 10);
        v /= 10;
    } while (v);
    write0(buf + i);
}

}  // namespace

extern "C" [[noreturn]] void Reset_Handler() {
    for (std::uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;) *d++ = *s++;
    for (std::uint32_t* d = &_sbss; d < &_ebss;) *d++ = 0;
#if defined(__ARM_FP)
    *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u) |= 0xFu << 20;  // CPACR: CP10, CP11 full access
    __asm__ volatile("dsb\n isb" ::: "memory");
#endif
    __libc_init_array();
    const int rc = camo_baremetal_run();
    if (g_error[0]) {
        write0("error: ");
        write0(g_error);
        write0("\n");
    }
    write0("status: ");
    write_dec(g_status);
    write0("\nhash_image: ");
    write_hex(g_hash_hi);
    write_hex(g_hash_lo);
    write0("\nfigure_pixels: ");
    write_dec(g_figure_pixels);
    write0("\nheap_peak_bytes: ");
    write_dec(g_heap_peak_bytes);
    write0("\n");
    exit_with(rc);
}

extern "C" [[noreturn]] void Fault_Handler() {
    write0("camo baremetal: fault\n");
    exit_with(3);
}

// The vector table: initial stack pointer, reset, then the system exceptions.
using Vector = void (*)();
extern "C" __attribute__((section(".vectors"), used)) const Vector g_vectors[16] = {
    reinterpret_cast<Vector>(&__stack_top), Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, nullptr, nullptr, nullptr, nullptr, Fault_Handler, Fault_Handler, nullptr,
    Fault_Handler, Fault_Handler};
