/* Counts the guest instructions a program executes under qemu-user (TCG plugin API v1, QEMU 7.2), in total
 * and between the program's own markers: a system call with number KP_ICOUNT_SYSCALL and arguments
 * (1, id) starts interval id, (2, id) ends it (tests/speed/icount.hpp makes them; qemu answers ENOSYS).
 * Writes "interval ID INSTRUCTIONS" per ended interval, in order, then "total INSTRUCTIONS" to out=FILE
 * (stderr without it). With profile=FILE it also writes "ADDRESS INSTRUCTIONS" per translation block
 * (tests/speed/icount.py --profile turns them into instructions per function). Instructions are counted per
 * translation block as it starts: exact for straight code, and the same few instructions of a marker's own
 * block on both ends of an interval. scripts/setup-icount builds it; use: qemu-aarch64 -plugin
 * libkp-icount.so,out=FILE PROGRAM ARGS */
#include <inttypes.h>
#include <qemu-plugin.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define KP_ICOUNT_SYSCALL 0x4b50 /* "KP": no Linux system call has this number */
#define KP_MAX_OPEN 64
#define KP_MAX_BLOCKS (1 << 20)

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

static uint64_t executed; /* guest instructions so far */
static uint64_t open_id[KP_MAX_OPEN], open_at[KP_MAX_OPEN];
static int open_count;
static FILE* out;
static FILE* profile;
struct block {
  uint64_t address, executed;
};
static struct block* blocks; /* one per translation, in profile mode */
static size_t block_count;

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb* tb) {
  (void)id;
  const size_t n = qemu_plugin_tb_n_insns(tb);
  qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &executed, n);
  if (blocks && block_count < KP_MAX_BLOCKS) {
    struct block* b = &blocks[block_count++];
    b->address = qemu_plugin_tb_vaddr(tb);
    qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &b->executed, n);
  }
}

static void on_syscall(qemu_plugin_id_t id, unsigned int vcpu, int64_t num, uint64_t op, uint64_t mark,
                       uint64_t a3, uint64_t a4, uint64_t a5, uint64_t a6, uint64_t a7, uint64_t a8) {
  (void)id, (void)vcpu, (void)a3, (void)a4, (void)a5, (void)a6, (void)a7, (void)a8;
  if (num != KP_ICOUNT_SYSCALL) return;
  if (op == 1 && open_count < KP_MAX_OPEN) {
    open_id[open_count] = mark;
    open_at[open_count++] = executed;
  } else if (op == 2) {
    for (int k = open_count - 1; k >= 0; --k) {
      if (open_id[k] != mark) continue;
      fprintf(out, "interval %" PRIu64 " %" PRIu64 "\n", mark, executed - open_at[k]);
      memmove(&open_id[k], &open_id[k + 1], (size_t)(open_count - k - 1) * sizeof open_id[0]);
      memmove(&open_at[k], &open_at[k + 1], (size_t)(open_count - k - 1) * sizeof open_at[0]);
      --open_count;
      break;
    }
  }
}

static void on_exit(qemu_plugin_id_t id, void* p) {
  (void)id, (void)p;
  fprintf(out, "total %" PRIu64 "\n", executed);
  if (out != stderr) fclose(out);
  for (size_t k = 0; profile && k < block_count; ++k)
    if (blocks[k].executed)
      fprintf(profile, "%" PRIx64 " %" PRIu64 "\n", blocks[k].address, blocks[k].executed);
  if (profile) fclose(profile);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t* info, int argc,
                                           char** argv) {
  (void)info;
  out = stderr;
  for (int i = 0; i < argc; i++) {
    const int is_out = strncmp(argv[i], "out=", 4) == 0, is_profile = strncmp(argv[i], "profile=", 8) == 0;
    if (!is_out && !is_profile) continue;
    const char* path = argv[i] + (is_out ? 4 : 8);
    FILE* f = fopen(path, "w");
    if (!f) {
      fprintf(stderr, "kp-icount: cannot write %s\n", path);
      return -1;
    }
    if (is_out) out = f;
    if (is_profile) {
      profile = f;
      blocks = calloc(KP_MAX_BLOCKS, sizeof *blocks);
      if (!blocks) return -1;
    }
  }
  qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
  qemu_plugin_register_vcpu_syscall_cb(id, on_syscall);
  qemu_plugin_register_atexit_cb(id, on_exit, NULL);
  return 0;
}
