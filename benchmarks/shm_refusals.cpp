// Counts the messages FastDDS's shared-memory transport could not hand to a receiver.
//
// Loaded with LD_PRELOAD into every process of a run (see shm_refusals.py). FastDDS 3.2
// sends a message to a receiving participant by pushing a descriptor into that
// participant's port, a ring in /dev/shm; when the ring is full the message is dropped
// without a word at the default log level, and the reliable protocol resends it after
// a heartbeat (late), or, for best-effort readers, never. This wraps the two exported
// functions on that path: SharedMemTransport::push_discard (to learn the receiving port)
// and SharedMemManager::Port::try_push (whose false result is a refusal), and writes
// the counts per receiving port to $SHM_REFUSALS_DIR/<pid>.txt every 2 s and at exit:
//   own <port>                 the port this process receives on (from its open "_el" lock file)
//   port <port> <pushed> <refused>
#include <dirent.h>
#include <dlfcn.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>

namespace {

const char* const PUSH_DISCARD =
    "_ZN8eprosima7fastdds4rtps18SharedMemTransport12push_discardERKSt10shared_ptrINS1_16SharedMemManager6BufferEERKNS1_9Locator_tE";
const char* const TRY_PUSH =
    "_ZN8eprosima7fastdds4rtps16SharedMemManager4Port8try_pushERKSt10shared_ptrINS2_6BufferEERb";
const char* const VERSION = "CODEABI_1.0";
const double REPORT_PERIOD = 2.0;

thread_local uint32_t receiving_port = 0;
std::mutex mutex;
std::map<uint32_t, std::pair<uint64_t, uint64_t>> counts;  // port -> (pushed, refused)
char path[512];  // a plain array: set in init(), which may run before dynamic initialisation
double last_report = 0.0;
unsigned own_ports[16];  // the ports this process was seen receiving on (kept: they are closed before exit)
int n_own = 0;

double monotonic() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

void* real(const char* name) {
    void* lib = dlopen("libfastdds.so.3.2", RTLD_NOW | RTLD_NOLOAD);
    void* f = lib ? dlvsym(lib, name, VERSION) : nullptr;
    if (!f) {
        fprintf(stderr, "shm_refusals: %s not found in libfastdds.so.3.2 (%s)\n", name, dlerror());
        abort();
    }
    return f;
}

void write_report() {  // with the mutex held
    if (!path[0]) return;
    char tmp[520];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE* out = fopen(tmp, "w");
    if (!out) return;
    if (DIR* fds = opendir("/proc/self/fd")) {
        while (dirent* e = readdir(fds)) {
            char link[64], target[512];
            snprintf(link, sizeof link, "/proc/self/fd/%s", e->d_name);
            ssize_t n = readlink(link, target, sizeof target - 1);
            if (n <= 0) continue;
            target[n] = 0;
            unsigned port;
            const char* name = strstr(target, "fastdds_port");
            if (!name || !strstr(name, "_el") || sscanf(name, "fastdds_port%u_el", &port) != 1) continue;
            bool known = false;
            for (int i = 0; i < n_own; i++) known = known || own_ports[i] == port;
            if (!known && n_own < 16) own_ports[n_own++] = port;
        }
        closedir(fds);
    }
    for (int i = 0; i < n_own; i++) fprintf(out, "own %u\n", own_ports[i]);
    for (const auto& kv : counts)
        fprintf(out, "port %u %llu %llu\n", kv.first, (unsigned long long)kv.second.first,
                (unsigned long long)kv.second.second);
    fclose(out);
    rename(tmp, path);
}

void report_at_exit() {
    std::lock_guard<std::mutex> lock(mutex);
    write_report();
}

__attribute__((constructor)) void init() {
    const char* dir = getenv("SHM_REFUSALS_DIR");
    if (!dir) return;
    snprintf(path, sizeof path, "%s/%d.txt", dir, (int)getpid());
    atexit(report_at_exit);
}

}  // namespace

extern "C" bool _ZN8eprosima7fastdds4rtps18SharedMemTransport12push_discardERKSt10shared_ptrINS1_16SharedMemManager6BufferEERKNS1_9Locator_tE(
        void* self, const void* buffer, const void* locator) {
    using Fn = bool (*)(void*, const void*, const void*);
    static Fn push_discard = reinterpret_cast<Fn>(real(PUSH_DISCARD));
    receiving_port = *reinterpret_cast<const uint32_t*>(static_cast<const char*>(locator) + 4);  // Locator_t::port
    return push_discard(self, buffer, locator);
}

extern "C" bool _ZN8eprosima7fastdds4rtps16SharedMemManager4Port8try_pushERKSt10shared_ptrINS2_6BufferEERb(
        void* self, const void* buffer, bool* listeners_active) {
    using Fn = bool (*)(void*, const void*, bool*);
    static Fn try_push = reinterpret_cast<Fn>(real(TRY_PUSH));
    bool pushed = try_push(self, buffer, listeners_active);
    std::lock_guard<std::mutex> lock(mutex);
    auto& c = counts[receiving_port];
    c.first++;
    if (!pushed && *listeners_active) c.second++;
    double now = monotonic();
    if (now - last_report >= REPORT_PERIOD) {
        last_report = now;
        write_report();
    }
    return pushed;
}
