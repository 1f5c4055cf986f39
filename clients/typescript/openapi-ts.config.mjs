// @hey-api/openapi-ts: the TypeScript client generated from the committed
// OpenAPI document into generated/ (ignored, rebuilt by `npm run generate`).
// Functions are named after the operationIds (plan, planBatch, evaluate, …),
// types after the schemas (PlanRequest, Obstacle, Problem, …). Every 2xx
// answer is checked at run time against the document's schema (zod); requests
// are not, so the server's own 422s can be tested. OPENAPI_DOCUMENT overrides
// the input (a path).
import { defineConfig } from '@hey-api/openapi-ts';

export default defineConfig({
  input: process.env.OPENAPI_DOCUMENT ?? '../../openapi/openapi.json',
  output: { path: 'generated' },
  logs: { file: false },
  parser: { validate_EXPERIMENTAL: 'strict' },
  plugins: [
    '@hey-api/client-fetch',
    '@hey-api/typescript',
    'zod',
    { name: '@hey-api/sdk', validator: { request: false, response: 'zod' } },
  ],
});
