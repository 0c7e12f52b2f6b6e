/* sandframe's Linux FMU binary: a shim in front of pythonfmu's binary.

   pythonfmu's binary does not link libpython. Inside a Python host (fmpy, libcosimpy, ...)
   that is right: it uses the interpreter already running. Any other host (a C program, ecos,
   a tool started from a desktop) could not even load it: "undefined symbol: _Py_NoneStruct".
   This shim links no Python either; at the first fmi2Instantiate it
     1. finds Python in the process (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) and, if it is
        running, loads nothing;
     2. otherwise loads a shared libpython with RTLD_GLOBAL (numpy's and numba's extension
        modules need its symbols too): the one the FMU was built with (resources/
        sandframe_python.cfg), else the `python3` on PATH's, else the system's of the same
        version ($SANDFRAME_LIBPYTHON overrides all), and starts it with that interpreter's
        path as program name ($SANDFRAME_PYTHON), so that a venv's pyvenv.cfg is found and
        its site-packages are on the path with no PYTHONHOME or PYTHONPATH;
     3. loads pythonfmu's binary (beside this file, PYTHONFMU_BINARY, with our exit fix) and
        forwards every FMI 2.0 call to it.
   Anything missing is an fmi2Fatal log message naming what was looked for, and a NULL
   instance, never a crash. Built by master/fmu/shim.py with the system C compiler. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

#ifndef PYTHONFMU_BINARY
#error "define PYTHONFMU_BINARY: the file name of pythonfmu's binary beside this one"
#endif

#define CFG_NAME "sandframe_python.cfg"
#define MSG_LEN 16384

typedef int py_is_initialized_t(void);
typedef void py_set_program_name_t(const wchar_t *);
typedef wchar_t *py_decode_locale_t(const char *, size_t *);
typedef void py_initialize_ex_t(int);
typedef void *py_eval_save_thread_t(void);
typedef const char *py_get_version_t(void);

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static void *inner = NULL; /* pythonfmu's binary, once loaded */

/* The folder holding this shared object (binaries/linux64/), with a trailing slash. */
static int own_folder(char *out, size_t n) {
    Dl_info info;
    if (!dladdr((void *)&own_folder, &info) || !info.dli_fname) return 0;
    const char *slash = strrchr(info.dli_fname, '/');
    size_t len = slash ? (size_t)(slash - info.dli_fname) + 1 : 0;
    if (len + 1 > n) return 0;
    memcpy(out, info.dli_fname, len);
    out[len] = '\0';
    return 1;
}

/* Value of "key=" in resources/sandframe_python.cfg (../../resources from binaries/linux64/). */
static int cfg_value(const char *folder, const char *key, char *out, size_t n) {
    char path[4096];
    snprintf(path, sizeof path, "%s../../resources/" CFG_NAME, folder);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    char line[4096];
    size_t klen = strlen(key);
    int found = 0;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, key, klen) == 0 && line[klen] == '=') {
            char *v = line + klen + 1;
            v[strcspn(v, "\r\n")] = '\0';
            snprintf(out, n, "%s", v);
            found = 1;
            break;
        }
    }
    fclose(f);
    return found;
}

/* A setting: the environment variable if set, else the cfg file's value. */
static int setting(const char *folder, const char *env, const char *key, char *out, size_t n) {
    const char *v = getenv(env);
    if (v && *v) {
        snprintf(out, n, "%s", v);
        return 1;
    }
    return cfg_value(folder, key, out, n);
}

static void *python_symbol(void *lib, const char *name) {
    void *s = dlsym(RTLD_DEFAULT, name);
    return s ? s : (lib ? dlsym(lib, name) : NULL);
}

/* Try to load one libpython with RTLD_GLOBAL; on failure append why to `tried`. */
static void *try_load(const char *lib, const char *from, char *tried) {
    void *h = dlopen(lib, RTLD_NOW | RTLD_GLOBAL);
    if (!h) {
        size_t used = strlen(tried);
        snprintf(tried + used, MSG_LEN - used, "\n  %s: %s", from, dlerror());
    }
    return h;
}

/* The `python3` on PATH (an activated venv's, or the system's): its shared libpython and its
   executable, asked of it once. 0 if there is none or it has no shared library. */
static int python_on_path(char *lib, char *exe, size_t n) {
    FILE *p = popen("python3 -c \"import sys, sysconfig as s; v = s.get_config_var; "
                    "print(v('LIBDIR') + '/' + v('INSTSONAME') if v('Py_ENABLE_SHARED') else ''); "
                    "print(sys.executable)\" 2>/dev/null", "r");
    if (!p) return 0;
    int ok = fgets(lib, (int)n, p) != NULL && fgets(exe, (int)n, p) != NULL;
    pclose(p);
    lib[strcspn(lib, "\r\n")] = '\0';
    exe[strcspn(exe, "\r\n")] = '\0';
    return ok && *lib && *exe;
}

/* Make sure a Python runtime is running in this process; 0 and a message in `why` if not.
   Where the process has none, the candidates, first that loads wins:
     $SANDFRAME_LIBPYTHON (with $SANDFRAME_PYTHON), alone when set;
     the Python that built the FMU (resources/sandframe_python.cfg);
     the `python3` on PATH;
     libpython3.X.so.1.0 of the building version, by the loader's search (a system Python). */
static int ensure_python(const char *folder, char *why, char *note) {
    char built[64] = "";
    cfg_value(folder, "version", built, sizeof built);
    void *lib = NULL;
    static char exe[4096]; /* program name of the Python started; "" for its default */
    exe[0] = '\0';
    py_is_initialized_t *is_init = (py_is_initialized_t *)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_init && is_init()) { /* a Python host: use its interpreter, as pythonfmu always did */
        py_get_version_t *ver = (py_get_version_t *)dlsym(RTLD_DEFAULT, "Py_GetVersion");
        const char *running = ver ? ver() : "";
        size_t bl = strlen(built);
        if (bl && (strncmp(running, built, bl) != 0 || (running[bl] != '.' && running[bl] != ' ')))
            snprintf(note, MSG_LEN,
                     "this FMU was built with Python %s; the host runs Python %.40s: it needs numpy "
                     "and numba (soil) or scipy (frame) installed for that Python (resources/requirements.txt)",
                     built, running);
        return 1;
    }
    if (!is_init) {
        char path[4096], tried[MSG_LEN] = "";
        const char *env = getenv("SANDFRAME_LIBPYTHON");
        if (env && *env) {
            lib = try_load(env, "$SANDFRAME_LIBPYTHON", tried);
            const char *e = getenv("SANDFRAME_PYTHON");
            if (lib && e) snprintf(exe, sizeof exe, "%s", e);
        } else {
            if (cfg_value(folder, "libpython", path, sizeof path)) {
                lib = try_load(path, "the Python that built this FMU (resources/" CFG_NAME ")", tried);
                if (lib && !setting(folder, "SANDFRAME_PYTHON", "executable", exe, sizeof exe)) exe[0] = '\0';
            }
            char pexe[4096];
            if (!lib && python_on_path(path, pexe, sizeof path)) {
                lib = try_load(path, "the python3 on PATH", tried);
                if (lib) snprintf(exe, sizeof exe, "%s", pexe);
            }
            if (!lib && *built) {
                snprintf(path, sizeof path, "libpython%s.so.1.0", built);
                lib = try_load(path, path, tried);
            }
        }
        if (!lib) {
            snprintf(why, MSG_LEN,
                     "no Python in this process, and none could be loaded; tried:%s\n"
                     "Install Python %s with numpy and numba (soil) or scipy (frame) and put its python3 "
                     "on PATH, or set SANDFRAME_LIBPYTHON to its shared libpython (and SANDFRAME_PYTHON "
                     "to its executable)",
                     *tried ? tried : " nothing (no resources/" CFG_NAME ")", *built ? built : "3");
            return 0;
        }
        is_init = (py_is_initialized_t *)python_symbol(lib, "Py_IsInitialized");
        if (!is_init) {
            snprintf(why, MSG_LEN, "the library loaded as libpython has no Py_IsInitialized");
            return 0;
        }
    }
    if (is_init()) return 1;
    /* Start it as that interpreter would start: its sys.prefix, a venv's site-packages. */
    py_set_program_name_t *set_name = (py_set_program_name_t *)python_symbol(lib, "Py_SetProgramName");
    py_decode_locale_t *decode = (py_decode_locale_t *)python_symbol(lib, "Py_DecodeLocale");
    py_initialize_ex_t *init = (py_initialize_ex_t *)python_symbol(lib, "Py_InitializeEx");
    py_eval_save_thread_t *save = (py_eval_save_thread_t *)python_symbol(lib, "PyEval_SaveThread");
    if (!init || !save) {
        snprintf(why, MSG_LEN, "the Python library lacks Py_InitializeEx or PyEval_SaveThread");
        return 0;
    }
    if (*exe && set_name && decode) {
        static wchar_t *program = NULL; /* Python keeps the pointer: never freed */
        program = decode(exe, NULL);
        if (program) set_name(program);
    }
    init(0); /* 0: leave the host's signal handlers alone */
    save();  /* release the GIL: pythonfmu takes it per call (PyGILState_Ensure) */
    return 1;
}

#define FORWARDS(X) \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives) \
    X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) \
    X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define DECLARE(name) static name##TYPE *p_##name = NULL;
FORWARDS(DECLARE)

/* Load Python (if needed) and pythonfmu's binary, once per process. */
static int load(char *why, char *note) {
    int ok = 1;
    pthread_mutex_lock(&load_lock);
    if (!inner) {
        char folder[4096];
        if (!own_folder(folder, sizeof folder)) {
            snprintf(why, MSG_LEN, "cannot find this binary's own folder (dladdr)");
            ok = 0;
        } else if (ensure_python(folder, why, note)) {
            char path[4200];
            snprintf(path, sizeof path, "%s%s", folder, PYTHONFMU_BINARY);
            void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
            if (!lib) {
                snprintf(why, MSG_LEN, "cannot load pythonfmu's binary %s: %s", path, dlerror());
                ok = 0;
            } else {
#define RESOLVE(name) \
    if (ok && !(p_##name = (name##TYPE *)dlsym(lib, #name))) { \
        snprintf(why, MSG_LEN, "%s lacks %s", path, #name); ok = 0; }
                FORWARDS(RESOLVE)
                if (ok) inner = lib;
            }
        } else {
            ok = 0;
        }
    }
    pthread_mutex_unlock(&load_lock);
    return ok;
}

/* `msg` as a printf format that prints it as it is: every '%' doubled. Python hosts (fmpy)
   print the format and never expand arguments; C hosts printf it back to one '%'. Returns a
   malloc'ed string (NULL when out of memory). */
static char *as_format(const char *msg) {
    size_t n = 1;
    for (const char *c = msg; *c; c++) n += (*c == '%') ? 2 : 1;
    char *out = malloc(n), *o = out;
    if (!out) return NULL;
    for (const char *c = msg; *c; c++) {
        if (*c == '%') *o++ = '%';
        *o++ = *c;
    }
    *o = '\0';
    return out;
}

static void say(const fmi2CallbackFunctions *cb, fmi2String instance, fmi2Status status,
                const char *category, const char *msg) {
    char *fmt = as_format(msg);
    if (cb && cb->logger && fmt)
        cb->logger(cb->componentEnvironment, instance, status, category, fmt);
    else
        fprintf(stderr, "%s: %s\n", instance ? instance : "sandframe FMU", msg);
    free(fmt);
}

/* Each instance's callbacks as pythonfmu sees them. pythonfmu drops every message, its fatal
   errors included, unless the host instantiates with loggingOn (fmpy's default is off), so a
   host saw only "fmi2Instantiate failed" with no reason. The shim instantiates pythonfmu with
   logging on and relays to the host what the host asked for: everything when its logging is
   on, else only the non-OK statuses (warnings, discards, errors, fatal), which FMI hosts are
   meant to see. */
typedef struct relay_t {
    fmi2CallbackFunctions mine; /* given to pythonfmu: componentEnvironment = this */
    const fmi2CallbackFunctions *host;
    int logging; /* the host's loggingOn / fmi2SetDebugLogging */
    fmi2Component comp;
    struct relay_t *next;
} relay_t;

static relay_t *relays = NULL; /* guarded by load_lock */

static void relay_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                      fmi2String message, ...) {
    relay_t *r = (relay_t *)env;
    if (!r->host->logger) return;
    if (!r->logging && (status == fmi2OK || status == fmi2Pending)) return;
    va_list ap, copy;
    va_start(ap, message);
    va_copy(copy, ap);
    int n = vsnprintf(NULL, 0, message, copy);
    va_end(copy);
    char *text = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (text) {
        vsnprintf(text, (size_t)n + 1, message, ap);
        char *fmt = as_format(text);
        if (fmt) r->host->logger(r->host->componentEnvironment, name, status, category, fmt);
        free(fmt);
        free(text);
    }
    va_end(ap);
}

static void relay_step_finished(fmi2ComponentEnvironment env, fmi2Status status) {
    relay_t *r = (relay_t *)env;
    if (r->host->stepFinished) r->host->stepFinished(r->host->componentEnvironment, status);
}

static relay_t *find_relay(fmi2Component c, int unlink) {
    pthread_mutex_lock(&load_lock);
    relay_t **p = &relays;
    while (*p && (*p)->comp != c) p = &(*p)->next;
    relay_t *r = *p;
    if (r && unlink) *p = r->next;
    pthread_mutex_unlock(&load_lock);
    return r;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char why[MSG_LEN] = "", note[MSG_LEN] = "";
    if (!load(why, note)) {
        say(functions, instanceName, fmi2Fatal, "logStatusFatal", why);
        return NULL;
    }
    if (*note) say(functions, instanceName, fmi2Warning, "logStatusWarning", note);
    relay_t *r = calloc(1, sizeof *r);
    if (!r || !functions) {
        free(r);
        return p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                                 loggingOn);
    }
    r->host = functions;
    r->logging = loggingOn;
    r->mine = (fmi2CallbackFunctions){relay_log, functions->allocateMemory, functions->freeMemory,
                                      relay_step_finished, r};
    fmi2Component c = p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &r->mine,
                                        visible, fmi2True);
    if (!c) {
        free(r);
        return NULL;
    }
    r->comp = c;
    pthread_mutex_lock(&load_lock);
    r->next = relays;
    relays = r;
    pthread_mutex_unlock(&load_lock);
    return c;
}

/* Every other call: a component exists only once load() succeeded, so the pointers are set.
   A host calling with no instance gets fmi2Error rather than a jump through NULL. */
#define GUARD(ret) if (!inner) return ret;

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    GUARD(fmi2Error)
    relay_t *r = find_relay(c, 0);
    if (!r) return p_fmi2SetDebugLogging(c, on, n, cats);
    r->logging = on; /* pythonfmu keeps logging so that errors still reach the host */
    return p_fmi2SetDebugLogging(c, fmi2True, n, cats);
}
void fmi2FreeInstance(fmi2Component c) {
    if (!inner) return;
    relay_t *r = find_relay(c, 1);
    p_fmi2FreeInstance(c);
    free(r); /* after pythonfmu's last message */
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    GUARD(fmi2Error) return p_fmi2SetupExperiment(c, tolDefined, tol, start, stopDefined, stop);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { GUARD(fmi2Error) return p_fmi2EnterInitializationMode(c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { GUARD(fmi2Error) return p_fmi2ExitInitializationMode(c); }
fmi2Status fmi2Terminate(fmi2Component c) { GUARD(fmi2Error) return p_fmi2Terminate(c); }
fmi2Status fmi2Reset(fmi2Component c) { GUARD(fmi2Error) return p_fmi2Reset(c); }

#define GETSET(kind, type, cnst) \
    fmi2Status fmi2Get##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[]) { \
        GUARD(fmi2Error) return p_fmi2Get##kind(c, vr, n, v); } \
    fmi2Status fmi2Set##kind(fmi2Component c, const fmi2ValueReference vr[], size_t n, const type v[]) { \
        GUARD(fmi2Error) return p_fmi2Set##kind(c, vr, n, v); }
GETSET(Real, fmi2Real, )
GETSET(Integer, fmi2Integer, )
GETSET(Boolean, fmi2Boolean, )
GETSET(String, fmi2String, )

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { GUARD(fmi2Error) return p_fmi2GetFMUstate(c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { GUARD(fmi2Error) return p_fmi2SetFMUstate(c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { GUARD(fmi2Error) return p_fmi2FreeFMUstate(c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    GUARD(fmi2Error) return p_fmi2SerializedFMUstateSize(c, s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    GUARD(fmi2Error) return p_fmi2SerializeFMUstate(c, s, b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    GUARD(fmi2Error) return p_fmi2DeSerializeFMUstate(c, b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    GUARD(fmi2Error) return p_fmi2GetDirectionalDerivative(c, u, nu, z, nz, du, dz);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GUARD(fmi2Error) return p_fmi2SetRealInputDerivatives(c, vr, n, order, value);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    GUARD(fmi2Error) return p_fmi2GetRealOutputDerivatives(c, vr, n, order, value);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    GUARD(fmi2Error) return p_fmi2DoStep(c, t, h, noSetPrior);
}
fmi2Status fmi2CancelStep(fmi2Component c) { GUARD(fmi2Error) return p_fmi2CancelStep(c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    GUARD(fmi2Error) return p_fmi2GetStatus(c, k, v);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    GUARD(fmi2Error) return p_fmi2GetRealStatus(c, k, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    GUARD(fmi2Error) return p_fmi2GetIntegerStatus(c, k, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    GUARD(fmi2Error) return p_fmi2GetBooleanStatus(c, k, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    GUARD(fmi2Error) return p_fmi2GetStringStatus(c, k, v);
}
