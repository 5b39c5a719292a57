/*
 * A host for one FMI 3.0 co-simulation FMU on FMI Library 3.0 (modelon-community/fmi-library):
 * the importer of the matrix (interop/importers.py) that runs each case of the cross-check tree.
 *
 *   fmil3_host FMU.fmu UNPACK_DIR STEP STOP OUT.csv [IN.csv]
 *
 * FMI Library unpacks the FMU and parses its model description; the FMU is instantiated, its
 * Float64 inputs set at the start (in initialization mode) and before each step from IN.csv
 * (time first, a column per input, linear between rows, the last row held), and its Float64
 * outputs written to OUT.csv at the start and after each step (the cross-check's CSV: quoted
 * names, time first). Exit 0, or 1 with the failing call on stderr; no status is ignored.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fmilib.h>

#define MAX_COLUMNS 64
#define MAX_LINE 65536

typedef struct {
    int n_rows, n_columns;
    char names[MAX_COLUMNS][128];
    double *values; /* n_rows x n_columns, time first */
} Table;

static int fail(const char *what) {
    fprintf(stderr, "fmil3_host: %s\n", what);
    return 1;
}

static void unquote(char *text) {
    size_t n = strlen(text);
    while (n && (text[n - 1] == '\n' || text[n - 1] == '\r' || text[n - 1] == ' ')) text[--n] = 0;
    if (n >= 2 && text[0] == '"' && text[n - 1] == '"') {
        memmove(text, text + 1, n - 2);
        text[n - 2] = 0;
    }
}

static int read_table(const char *path, Table *table) {
    FILE *file = fopen(path, "r");
    if (!file) return 0;
    static char line[MAX_LINE];
    int ok = fgets(line, sizeof line, file) != NULL;
    table->n_columns = 0;
    for (char *cell = ok ? strtok(line, ",") : NULL; cell && table->n_columns < MAX_COLUMNS; cell = strtok(NULL, ",")) {
        unquote(cell);
        snprintf(table->names[table->n_columns++], sizeof table->names[0], "%s", cell);
    }
    size_t capacity = 1024;
    table->values = malloc(capacity * table->n_columns * sizeof(double));
    table->n_rows = 0;
    while (ok && table->values && fgets(line, sizeof line, file)) {
        if ((size_t)table->n_rows == capacity) {
            capacity *= 2;
            table->values = realloc(table->values, capacity * table->n_columns * sizeof(double));
            if (!table->values) break;
        }
        char *cursor = line;
        for (int j = 0; j < table->n_columns; j++) {
            char *end;
            table->values[table->n_rows * table->n_columns + j] = strtod(cursor, &end);
            ok = end != cursor;
            cursor = *end == ',' ? end + 1 : end;
        }
        table->n_rows++;
    }
    fclose(file);
    return ok && table->values && table->n_rows > 0;
}

/* column j of the table at time t: linear between rows, the first and last rows held outside */
static double at(const Table *table, int j, double t) {
    const double *v = table->values;
    int n = table->n_rows, c = table->n_columns;
    if (t <= v[0]) return v[j];
    for (int i = 1; i < n; i++) {
        double t0 = v[(i - 1) * c], t1 = v[i * c];
        if (t <= t1) return t1 > t0 ? v[(i - 1) * c + j] + (v[i * c + j] - v[(i - 1) * c + j]) * (t - t0) / (t1 - t0) : v[i * c + j];
    }
    return v[(n - 1) * c + j];
}

static void logger(fmi3_instance_environment_t env, fmi3_status_t status, fmi3_string_t category, fmi3_string_t message) {
    (void)env;
    if (status > fmi3_status_warning) fprintf(stderr, "fmil3_host: FMU [%s]: %s\n", category ? category : "", message ? message : "");
}

/* The Float64 inputs the table gives (each with its column), and every Float64 output. */
typedef struct {
    fmi3_value_reference_t in_vr[MAX_COLUMNS], out_vr[MAX_COLUMNS];
    int in_column[MAX_COLUMNS], n_in, n_out;
    const char *out_name[MAX_COLUMNS];
} Ports;

static void find_ports(fmi3_import_variable_list_t *list, const Table *inputs, Ports *p) {
    for (size_t i = 0; i < fmi3_import_get_variable_list_size(list); i++) {
        fmi3_import_variable_t *v = fmi3_import_get_variable(list, i);
        if (fmi3_import_get_variable_base_type(v) != fmi3_base_type_float64) continue;
        fmi3_causality_enu_t causality = fmi3_import_get_variable_causality(v);
        const char *name = fmi3_import_get_variable_name(v);
        if (causality == fmi3_causality_enu_output && p->n_out < MAX_COLUMNS) {
            p->out_vr[p->n_out] = fmi3_import_get_variable_vr(v);
            p->out_name[p->n_out++] = name;
        } else if (causality == fmi3_causality_enu_input) {
            for (int j = 1; j < inputs->n_columns; j++)
                if (strcmp(inputs->names[j], name) == 0 && p->n_in < MAX_COLUMNS) {
                    p->in_vr[p->n_in] = fmi3_import_get_variable_vr(v);
                    p->in_column[p->n_in++] = j;
                }
        }
    }
}

int main(int argc, char **argv) {
    if (argc < 6) return fail("usage: fmil3_host FMU.fmu UNPACK_DIR STEP STOP OUT.csv [IN.csv]");
    const char *fmu_path = argv[1], *dir = argv[2], *out_path = argv[5];
    double h = atof(argv[3]), stop = atof(argv[4]);
    Table inputs = {0};
    if (argc > 6 && !read_table(argv[6], &inputs)) return fail("cannot read the input file");

    jm_callbacks *callbacks = jm_get_default_callbacks();
    fmi_import_context_t *context = fmi_import_allocate_context(callbacks);
    if (fmi_import_get_fmi_version(context, fmu_path, dir) != fmi_version_3_0_enu) return fail("not an FMI 3.0 FMU");
    fmi3_import_t *fmu = fmi3_import_parse_xml(context, dir, NULL);
    if (!fmu) return fail("fmi3_import_parse_xml failed");
    if (fmi3_import_create_dllfmu(fmu, fmi3_fmu_kind_cs, NULL, logger) != jm_status_success)
        return fail("fmi3_import_create_dllfmu failed (the binary does not load)");

    Ports ports = {0};
    fmi3_import_variable_list_t *list = fmi3_import_get_variable_list(fmu, 0);
    find_ports(list, &inputs, &ports);
    fmi3_value_reference_t *in_vr = ports.in_vr, *out_vr = ports.out_vr;
    int *in_column = ports.in_column, n_in = ports.n_in, n_out = ports.n_out;
    const char **out_name = ports.out_name;

    char resources[4096];
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    if (fmi3_import_instantiate_co_simulation(fmu, "model", resources, fmi3_false, fmi3_true, fmi3_false, fmi3_false, NULL, 0, NULL) != jm_status_success)
        return fail("fmi3InstantiateCoSimulation returned NULL");
    FILE *out = fopen(out_path, "w");
    if (!out) return fail("cannot write the output file");
    fprintf(out, "\"time\"");
    for (int j = 0; j < n_out; j++) fprintf(out, ",\"%s\"", out_name[j]);
    fprintf(out, "\n");

    double in_values[MAX_COLUMNS], out_values[MAX_COLUMNS];
#define CHECK(call, name) \
    if ((call) > fmi3_status_warning) return fail(name " failed");
#define SET_INPUTS(t)                                                                 \
    if (n_in) {                                                                       \
        for (int j = 0; j < n_in; j++) in_values[j] = at(&inputs, in_column[j], (t)); \
        CHECK(fmi3_import_set_float64(fmu, in_vr, n_in, in_values, n_in), "fmi3SetFloat64")       \
    }
#define WRITE_ROW(t)                                                                   \
    CHECK(fmi3_import_get_float64(fmu, out_vr, n_out, out_values, n_out), "fmi3GetFloat64") \
    fprintf(out, "%.17g", (t));                                                        \
    for (int j = 0; j < n_out; j++) fprintf(out, ",%.17g", out_values[j]);             \
    fprintf(out, "\n");

    CHECK(fmi3_import_enter_initialization_mode(fmu, fmi3_false, 0.0, 0.0, fmi3_true, stop), "fmi3EnterInitializationMode")
    SET_INPUTS(0.0)
    CHECK(fmi3_import_exit_initialization_mode(fmu), "fmi3ExitInitializationMode")
    WRITE_ROW(0.0)
    long steps = lround(stop / h);
    for (long k = 0; k < steps; k++) {
        double t = k * h;
        fmi3_boolean_t event = fmi3_false, terminate = fmi3_false, early = fmi3_false;
        fmi3_float64_t last = t;
        SET_INPUTS(t)
        CHECK(fmi3_import_do_step(fmu, t, h, fmi3_true, &event, &terminate, &early, &last), "fmi3DoStep")
        if (terminate) return fail("the FMU asked to terminate");
        WRITE_ROW((k + 1) * h)
    }
    fclose(out);
    CHECK(fmi3_import_terminate(fmu), "fmi3Terminate")
    fmi3_import_free_instance(fmu);
    fmi3_import_free_variable_list(list);
    fmi3_import_destroy_dllfmu(fmu);
    fmi3_import_free(fmu);
    fmi_import_free_context(context);
    free(inputs.values);
    return 0;
}
