/* The start-up CPU check of `gnomon::cpu` (src/cpu.rs says why it is C).
 *
 * build.rs compiles this file for the x86-64 baseline, whatever the Rust code is compiled
 * for, so it runs on any x86-64 CPU; it generates gnomon_cpu_checks.h, one
 * X("rust-name", "gcc-name") line for each extension the Rust build uses. GCC's and clang's
 * __builtin_cpu_supports asks CPUID, and XCR0 for the AVX and AVX-512 register state. */
#include <pthread.h>
#include <stddef.h>
#include <string.h>
#include <unistd.h>

/* Every name of an extension, with a space before each: far less than this. Filled once
 * (pthread_once), so that callers on several threads read a finished answer. */
static char missing[512];
static pthread_once_t filled = PTHREAD_ONCE_INIT;

/* Unused in a baseline build, whose header is empty. */
__attribute__((unused)) static void add(const char *name) {
    size_t used = strlen(missing), more = strlen(name);
    if (used + more + 2 > sizeof missing) {
        return;
    }
    missing[used] = ' ';
    memcpy(missing + used + 1, name, more + 1);
}

static void fill(void) {
    __builtin_cpu_init();
    missing[0] = '\0';
#define X(rust, gcc)                      \
    if (!__builtin_cpu_supports(gcc)) { \
        add(rust);                        \
    }
#include "gnomon_cpu_checks.h"
#undef X
}

/* The extensions the Rust build uses that this CPU lacks, each after a space; NULL if none. */
const char *gnomon_cpu_missing_c(void) {
    pthread_once(&filled, fill);
    return missing[0] ? missing : NULL;
}

static void say(const char *text) {
    size_t left = strlen(text);
    while (left > 0) {
        ssize_t n = write(2, text, left);
        if (n <= 0) {
            return;
        }
        text += n;
        left -= (size_t)n;
    }
}

/* For the command line, before any of its Rust code: on a CPU that lacks an extension the
 * build uses, says which and exits 2. */
void gnomon_cpu_exit_if_unsupported_c(void) {
    const char *lacking = gnomon_cpu_missing_c();
    if (lacking == NULL) {
        return;
    }
    say("gnomon: this build uses the CPU extensions");
    say(lacking);
    say(", which this CPU lacks; rebuild gnomon for this CPU (without -C target-cpu in RUSTFLAGS"
        " or .cargo/config.toml: the default build runs on any x86-64 CPU)\n");
    _exit(2);
}
