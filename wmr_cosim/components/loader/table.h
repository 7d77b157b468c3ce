/*
 * The table of one FMU, as both loaders read it: WMR_MODEL_NAME, WMR_GUID (FMI 3.0: the
 * instantiationToken), WMR_REAL_LIBRARY, WMR_LIBPYTHON, WMR_LIBPYTHON_SONAME, WMR_BUNDLE,
 * WMR_BUNDLE_PATH, and WMR_VARIABLES[] =
 * {name, type, causality} indexed by value reference, WMR_N_VARIABLES of them.  They are defined by
 * the FMU's generated wmr_table.c (written by wmr_cosim.components.loader), which is linked with the
 * loader's code, compiled once for all FMUs.  WMR_REFUSAL_VR, WMR_START_TIME_VR and WMR_STOP_TIME_VR,
 * the same for every FMU, are given to that compilation (-D).
 */
#ifndef WMR_TABLE_H
#define WMR_TABLE_H

typedef struct { const char *name; char type; char causality; } wmr_variable;
enum { TYPE_REAL = 'R', TYPE_INTEGER = 'I' };
enum { C_INPUT = 'i', C_OUTPUT = 'o', C_PARAMETER = 'p', C_CALCULATED = 'c', C_INDEPENDENT = 't', C_LOCAL = 'l' };

extern const char WMR_MODEL_NAME[], WMR_GUID[], WMR_REAL_LIBRARY[], WMR_LIBPYTHON[], WMR_LIBPYTHON_SONAME[];
/* The interpreter the FMU carries (loader/bundle.py): its folder beside the loader, "" for none, and its
 * module path, entries relative to that folder separated by ':'. */
extern const char WMR_BUNDLE[], WMR_BUNDLE_PATH[];
#define WMR_BUNDLE_MANIFEST "wmr_python.json"
extern const wmr_variable WMR_VARIABLES[];
extern const unsigned WMR_N_VARIABLES;

#define N_VARIABLES WMR_N_VARIABLES

#endif
